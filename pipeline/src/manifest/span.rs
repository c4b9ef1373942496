//! Where each key of a manifest sits: dotted key paths ↔ byte spans ↔ line and column.
//!
//! The document is parsed once more with toml's span-keeping [`toml::de::DeTable`], so that
//! both serde errors (which carry a span but no key) and validation errors (which carry a key
//! but no span) can be reported with file, line:column and key path.

use std::ops::Range;
use std::path::{Path, PathBuf};

use toml::de::{DeTable, DeValue};

use super::validate::ValidationError;
use super::ManifestError;

#[derive(Clone, Debug)]
struct Entry {
    path: String,
    key_span: Range<usize>,
    value_span: Range<usize>,
}

/// Key paths and spans of one manifest text.
#[derive(Clone, Debug)]
pub struct SpanIndex<'a> {
    text: &'a str,
    file: PathBuf,
    entries: Vec<Entry>,
}

/// 1-based (line, column) of byte `offset` in `text`; the column counts characters.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let col = text[line_start..offset].chars().count() + 1;
    (line, col)
}

fn one_line(message: &str) -> String {
    message
        .trim()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ")
}

impl<'a> SpanIndex<'a> {
    /// Parses `text`; a malformed document is refused with the parser's line and column.
    pub fn parse(text: &'a str, file: &Path) -> Result<Self, ManifestError> {
        let table = DeTable::parse(text).map_err(|e| ManifestError {
            file: file.to_path_buf(),
            key: String::new(),
            message: format!("malformed TOML: {}", one_line(e.message())),
            allowed: None,
            line_col: e.span().map(|s| line_col(text, s.start)),
        })?;
        let mut entries = Vec::new();
        walk_table(table.get_ref(), "", &mut entries);
        Ok(Self {
            text,
            file: file.to_path_buf(),
            entries,
        })
    }

    fn error(&self, key: String, message: String, allowed: Option<String>) -> ManifestError {
        let line_col = self
            .find_key(&key)
            .map(|offset| line_col(self.text, offset));
        ManifestError {
            file: self.file.clone(),
            key,
            message,
            allowed,
            line_col,
        }
    }

    /// Byte offset of `key`, or of its nearest written ancestor (where its value starts: the
    /// `[` of a table header).
    fn find_key(&self, key: &str) -> Option<usize> {
        if let Some(e) = self.entries.iter().find(|e| e.path == key) {
            return Some(e.key_span.start);
        }
        let mut key = key;
        loop {
            let cut = key.rfind(['.', '['])?;
            key = &key[..cut];
            if let Some(e) = self.entries.iter().find(|e| e.path == key) {
                return Some(e.value_span.start);
            }
        }
    }

    /// The innermost entry whose key or value span covers `span`.
    fn entry_at(&self, span: &Range<usize>) -> Option<&Entry> {
        self.entries
            .iter()
            .filter(|e| {
                e.key_span == *span
                    || (e.value_span.start <= span.start && span.end <= e.value_span.end)
            })
            .min_by_key(|e| (e.key_span != *span, e.value_span.len()))
    }

    /// A serde error of `toml::from_str` on the same text, with key path and position.
    pub fn serde_error(&self, e: &toml::de::Error) -> ManifestError {
        let raw = one_line(e.message());
        let span = e.span();
        let entry = span.as_ref().and_then(|s| self.entry_at(s));
        let at_path = entry.map_or(String::new(), |e| e.path.clone());
        // Without an entry (a missing top-level section) the span is the whole document and
        // no position is better than 1:1.
        let position = match (span.as_ref(), entry) {
            (Some(s), Some(en)) if en.key_span == *s => {
                Some(line_col(self.text, en.key_span.start))
            }
            (Some(s), Some(_)) => Some(line_col(self.text, s.start)),
            _ => None,
        };
        let join = |parent: &str, child: &str| {
            if parent.is_empty() {
                child.to_owned()
            } else {
                format!("{parent}.{child}")
            }
        };
        let (key, message, allowed) = if let Some(rest) = raw.strip_prefix("unknown field `") {
            let (name, tail) = rest.split_once('`').unwrap_or((rest, ""));
            // toml reports the unknown key's own span; the entry found is the key itself.
            let key = match entry {
                Some(en) if en.path.ends_with(name) => en.path.clone(),
                _ => join(&at_path, name),
            };
            let allowed = tail.strip_prefix(", expected ").map(str::to_owned);
            let allowed = match allowed.as_deref() {
                Some("there are no fields") | None => Some("no keys here".to_owned()),
                Some(list) => Some(list.to_owned()),
            };
            (key, format!("unknown key `{name}`"), allowed)
        } else if let Some(rest) = raw.strip_prefix("missing field `") {
            let name = rest.split_once('`').map_or(rest, |(n, _)| n);
            (
                join(&at_path, name),
                "required key is missing".to_owned(),
                None,
            )
        } else if let Some((what, expected)) = raw.split_once(", expected ") {
            (
                at_path,
                what.to_owned(),
                Some(plain_type(expected).to_owned()),
            )
        } else {
            (at_path, raw, None)
        };
        let mut err = self.error(key, message, allowed);
        err.line_col = position;
        err
    }

    /// A validation error located in the text.
    pub fn locate(&self, e: ValidationError) -> ManifestError {
        self.error(e.key, e.message, e.allowed)
    }
}

/// serde's Rust type names in words.
fn plain_type(expected: &str) -> &str {
    match expected {
        "u64" | "usize" => "a non-negative integer",
        "u32" => "a non-negative integer below 2^32",
        "f64" => "a number",
        other => other,
    }
}

fn walk_table(table: &DeTable<'_>, prefix: &str, out: &mut Vec<Entry>) {
    for (k, v) in table.iter() {
        let path = if prefix.is_empty() {
            k.get_ref().to_string()
        } else {
            format!("{prefix}.{}", k.get_ref())
        };
        out.push(Entry {
            path: path.clone(),
            key_span: k.span(),
            value_span: v.span(),
        });
        walk_value(v.get_ref(), &path, out);
    }
}

fn walk_value(value: &DeValue<'_>, path: &str, out: &mut Vec<Entry>) {
    match value {
        DeValue::Table(t) => walk_table(t, path, out),
        DeValue::Array(items) => {
            for (i, item) in items.iter().enumerate() {
                let item_path = format!("{path}[{i}]");
                out.push(Entry {
                    path: item_path.clone(),
                    key_span: item.span(),
                    value_span: item.span(),
                });
                walk_value(item.get_ref(), &item_path, out);
            }
        }
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_and_column_count_characters() {
        let text = "a = 1\nbé = 2\n";
        assert_eq!(line_col(text, 0), (1, 1));
        assert_eq!(line_col(text, 6), (2, 1));
        let off = text.find("= 2").unwrap();
        assert_eq!(line_col(text, off), (2, 4));
        assert_eq!(line_col(text, 10_000), (3, 1));
    }

    #[test]
    fn paths_of_nested_tables_and_arrays() {
        let text = "[sweep]\nmu_p = [0.1, 0.2]\n[[sweep.pairs]]\nsigma_n_pa = 1.0\n";
        let idx = SpanIndex::parse(text, Path::new("m.toml")).unwrap();
        let paths: Vec<&str> = idx.entries.iter().map(|e| e.path.as_str()).collect();
        assert!(paths.contains(&"sweep.mu_p[1]"), "{paths:?}");
        assert!(paths.contains(&"sweep.pairs[0].sigma_n_pa"), "{paths:?}");
        let at = idx.find_key("sweep.pairs[0].sigma_n_pa").unwrap();
        assert_eq!(line_col(text, at), (4, 1));
        // A key that is not written falls back to its table.
        let at = idx.find_key("sweep.inertial_number").unwrap();
        assert_eq!(line_col(text, at), (1, 1));
    }

    #[test]
    fn malformed_toml_has_a_position() {
        let err = SpanIndex::parse("a = 1\nb = \n", Path::new("m.toml")).unwrap_err();
        assert_eq!(err.line_col.map(|p| p.0), Some(2));
        assert!(err.message.starts_with("malformed TOML"), "{err}");
    }
}

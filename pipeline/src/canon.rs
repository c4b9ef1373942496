//! Canonical bytes of stage inputs: the text that stage keys hash.
//!
//! The format is line-oriented UTF-8, one value per line, `path=tag:value\n`, written in the
//! fixed order in which a type's [`Canonical`] impl visits its fields (never a map's order):
//!
//! - `f:` a finite `f64` in Rust's shortest round-trip scientific form (`{:e}`: `2.65e3`,
//!   `1e-1`); the digits are the unique shortest ones that parse back to the same bits.
//!   Non-finite values are refused ([`CanonWriter::finish`] reports the first one).
//! - `u:` / `i:` integers in decimal, `b:` booleans (`true` / `false`),
//! - `s:` strings length-prefixed (`s:5:hello`), so that no content can forge a line break,
//! - `v:` an enum variant's name.
//!
//! Paths are the dotted names of the fields the impls visit (`pack.contact.material.poisson`).
//! Nothing environment-dependent (paths, times, host names, thread counts) is ever written:
//! [`granrheo_sim::spec::Numerics::threads`] is deliberately skipped.

use std::fmt::Write as _;

use granrheo_sim::spec::{
    CellSpec, ContactSpec, Dissipation, Material, NormalFloor, Numerics, PackSpec, RecordRequest,
    SettleDynamics, SizeDistribution, WallContactMass, WallControl, WallLayer,
};

/// Accumulates canonical text. Create with [`CanonWriter::new`], visit values, then
/// [`CanonWriter::finish`].
#[derive(Debug, Default, Clone)]
pub struct CanonWriter {
    text: String,
    path: Vec<String>,
    non_finite: Option<String>,
}

/// A non-finite float reached the canonical writer (validation should have refused it).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NonFiniteValue {
    /// Dotted path of the offending field.
    pub path: String,
}

impl std::fmt::Display for NonFiniteValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "non-finite value at `{}` cannot be hashed", self.path)
    }
}

impl std::error::Error for NonFiniteValue {}

/// A type with a canonical byte form (fixed field order, no environment values).
pub trait Canonical {
    /// Writes this value's fields into `w` (inside whatever scope the caller opened).
    fn write_canonical(&self, w: &mut CanonWriter);
}

impl CanonWriter {
    /// An empty writer.
    pub fn new() -> Self {
        Self::default()
    }

    fn line(&mut self, name: &str, tag: char, value: std::fmt::Arguments<'_>) {
        for p in &self.path {
            self.text.push_str(p);
            self.text.push('.');
        }
        self.text.push_str(name);
        self.text.push('=');
        self.text.push(tag);
        self.text.push(':');
        // Writing into a String cannot fail.
        let _ = self.text.write_fmt(value);
        self.text.push('\n');
    }

    fn full_path(&self, name: &str) -> String {
        let mut s = String::new();
        for p in &self.path {
            s.push_str(p);
            s.push('.');
        }
        s.push_str(name);
        s
    }

    /// A float (must be finite; `-0.0` and `0.0` are written differently, as their bits differ).
    pub fn f64(&mut self, name: &str, value: f64) {
        if !value.is_finite() && self.non_finite.is_none() {
            self.non_finite = Some(self.full_path(name));
        }
        // −0.0 and 0.0 are one input (they compare equal and give the same physics): one text.
        let value = if value == 0.0 { 0.0 } else { value };
        self.line(name, 'f', format_args!("{value:e}"));
    }

    /// An optional float: `n:` when absent.
    pub fn opt_f64(&mut self, name: &str, value: Option<f64>) {
        match value {
            Some(v) => self.f64(name, v),
            None => self.line(name, 'n', format_args!("")),
        }
    }

    /// An unsigned integer.
    pub fn u64(&mut self, name: &str, value: u64) {
        self.line(name, 'u', format_args!("{value}"));
    }

    /// A signed integer.
    pub fn i64(&mut self, name: &str, value: i64) {
        self.line(name, 'i', format_args!("{value}"));
    }

    /// A boolean.
    pub fn bool(&mut self, name: &str, value: bool) {
        self.line(name, 'b', format_args!("{value}"));
    }

    /// A string, length-prefixed in bytes.
    pub fn str(&mut self, name: &str, value: &str) {
        self.line(name, 's', format_args!("{}:{value}", value.len()));
    }

    /// An enum variant's name.
    pub fn variant(&mut self, name: &str, variant: &str) {
        self.line(name, 'v', format_args!("{variant}"));
    }

    /// A nested value under `name`.
    pub fn value<T: Canonical + ?Sized>(&mut self, name: &str, value: &T) {
        self.path.push(name.to_owned());
        value.write_canonical(self);
        self.path.pop();
    }

    /// A list of floats: its length, then each element as `name.<index>`.
    pub fn f64_list(&mut self, name: &str, values: &[f64]) {
        self.u64(&format!("{name}.len"), values.len() as u64);
        for (i, v) in values.iter().enumerate() {
            self.f64(&format!("{name}.{i}"), *v);
        }
    }

    /// The canonical bytes, or the first non-finite field.
    pub fn finish(self) -> Result<Vec<u8>, NonFiniteValue> {
        match self.non_finite {
            Some(path) => Err(NonFiniteValue { path }),
            None => Ok(self.text.into_bytes()),
        }
    }

    /// The text written so far (for display in `plan --why` style diagnostics).
    pub fn as_str(&self) -> &str {
        &self.text
    }
}

/// Canonical bytes of one value, or the first non-finite field.
pub fn to_canonical_bytes<T: Canonical + ?Sized>(value: &T) -> Result<Vec<u8>, NonFiniteValue> {
    let mut w = CanonWriter::new();
    value.write_canonical(&mut w);
    w.finish()
}

impl Canonical for Material {
    fn write_canonical(&self, w: &mut CanonWriter) {
        w.f64("youngs_pa", self.youngs_pa);
        w.f64("poisson", self.poisson);
        w.f64("density_kg_m3", self.density_kg_m3);
    }
}

impl Canonical for Dissipation {
    fn write_canonical(&self, w: &mut CanonWriter) {
        match *self {
            Dissipation::Alpha(alpha) => {
                w.variant("kind", "alpha");
                w.f64("alpha", alpha);
            }
            Dissipation::Restitution(e) => {
                w.variant("kind", "restitution");
                w.f64("restitution", e);
            }
        }
    }
}

impl Canonical for NormalFloor {
    fn write_canonical(&self, w: &mut CanonWriter) {
        let name = match self {
            NormalFloor::Unclamped => "unclamped",
            NormalFloor::ClampedAtZero => "clamped",
        };
        w.variant("kind", name);
    }
}

impl Canonical for ContactSpec {
    fn write_canonical(&self, w: &mut CanonWriter) {
        w.value("material", &self.material);
        w.value("dissipation", &self.dissipation);
        w.value("normal_floor", &self.normal_floor);
        w.f64("mu_p", self.mu_p);
    }
}

impl Canonical for SizeDistribution {
    fn write_canonical(&self, w: &mut CanonWriter) {
        w.variant("kind", "uniform");
        w.f64("d_min_m", self.d_min_m);
        w.f64("d_max_m", self.d_max_m);
    }
}

impl Canonical for CellSpec {
    fn write_canonical(&self, w: &mut CanonWriter) {
        w.f64("lx_m", self.lx_m);
        w.f64("ly_m", self.ly_m);
        w.u64("n_mobile", self.n_mobile as u64);
    }
}

/// Thread count is skipped: results never depend on it, so keys must not either.
impl Canonical for Numerics {
    fn write_canonical(&self, w: &mut CanonWriter) {
        w.f64("dt_fraction", self.dt_fraction);
        w.f64("skin_m", self.skin_m);
        w.f64("max_overlap_fraction", self.max_overlap_fraction);
    }
}

impl Canonical for WallControl {
    fn write_canonical(&self, w: &mut CanonWriter) {
        w.f64("mass_factor", self.mass_factor);
        w.f64("damping_ratio", self.damping_ratio);
        w.value("contact_mass", &self.contact_mass);
        // Written only when not the default layer, so that every earlier key is unchanged.
        if self.layer != WallLayer::NO_PASSABLE_HOLES {
            w.f64(
                "layer.rsa_attempts_per_disk",
                self.layer.rsa_attempts_per_disk,
            );
            w.f64("layer.hole_fill_fraction", self.layer.hole_fill_fraction);
            w.bool("layer.monodisperse", self.layer.monodisperse);
        }
    }
}

impl Canonical for WallContactMass {
    fn write_canonical(&self, w: &mut CanonWriter) {
        let name = match self {
            WallContactMass::Body => "body",
            WallContactMass::GluedSphere => "glued_sphere",
        };
        w.variant("kind", name);
    }
}

impl Canonical for PackSpec {
    fn write_canonical(&self, w: &mut CanonWriter) {
        w.value("contact", &self.contact);
        w.value("sizes", &self.sizes);
        w.value("cell", &self.cell);
        w.f64("sigma_n_pa", self.sigma_n_pa);
        w.u64("seed", self.seed);
        w.value("numerics", &self.numerics);
        w.value("wall", &self.wall);
        w.f64("ke_per_sphere_tolerance", self.ke_per_sphere_tolerance);
        w.u64("max_steps", self.max_steps);
        // Written only when not the default, so that every earlier key is unchanged.
        match self.settle {
            SettleDynamics::Inertial => {}
            SettleDynamics::Fire => w.variant("settle", "fire"),
        }
        if self.approach_overlap_fraction != granrheo_sim::pack::APPROACH_OVERLAP_FRACTION {
            w.f64("approach_overlap_fraction", self.approach_overlap_fraction);
        }
    }
}

impl Canonical for RecordRequest {
    fn write_canonical(&self, w: &mut CanonWriter) {
        w.u64("sample_every_steps", self.sample_every_steps);
        w.bool("bulk_stress", self.bulk_stress);
        w.u64("snapshot_every_steps", self.snapshot_every_steps);
        w.bool("snapshot_particles", self.snapshot_particles);
        w.bool("snapshot_contacts", self.snapshot_contacts);
        // Written only when asked, so that the canonical text (and every key) of a run
        // without it is what it was before chaining existed.
        if self.final_state {
            w.bool("final_state", true);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Pair(f64, &'static str);
    impl Canonical for Pair {
        fn write_canonical(&self, w: &mut CanonWriter) {
            w.f64("x", self.0);
            w.str("label", self.1);
        }
    }

    #[test]
    fn floats_are_shortest_round_trip_scientific() {
        let mut w = CanonWriter::new();
        w.f64("a", 0.1);
        w.f64("b", 2650.0);
        w.f64("c", 1e-5);
        w.f64("d", 29e9);
        w.f64("e", -0.0);
        let text = String::from_utf8(w.finish().unwrap()).unwrap();
        assert_eq!(
            text,
            "a=f:1e-1\nb=f:2.65e3\nc=f:1e-5\nd=f:2.9e10\ne=f:0e0\n"
        );
        for line in text.lines() {
            let v: f64 = line.split_once(":").unwrap().1.parse().unwrap();
            assert!(v.is_finite());
        }
    }

    #[test]
    fn round_trip_of_awkward_floats_is_exact() {
        for v in [
            0.1 + 0.2,
            1.0 / 3.0,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            2.0_f64.sqrt(),
        ] {
            let mut w = CanonWriter::new();
            w.f64("v", v);
            let text = String::from_utf8(w.finish().unwrap()).unwrap();
            let back: f64 = text
                .trim_end()
                .strip_prefix("v=f:")
                .unwrap()
                .parse()
                .unwrap();
            assert_eq!(back.to_bits(), v.to_bits(), "{text}");
        }
    }

    #[test]
    fn non_finite_is_refused_with_its_path() {
        let mut w = CanonWriter::new();
        w.value("outer", &Pair(f64::NAN, "x"));
        w.value("other", &Pair(f64::INFINITY, "y"));
        assert_eq!(w.finish().unwrap_err().path, "outer.x");
    }

    #[test]
    fn strings_cannot_forge_lines() {
        let a = to_canonical_bytes(&Pair(1.0, "p\nx=f:2e0")).unwrap();
        let b = to_canonical_bytes(&Pair(1.0, "p")).unwrap();
        assert_ne!(a, b);
        assert!(String::from_utf8(a)
            .unwrap()
            .contains("label=s:9:p\nx=f:2e0\n"));
    }

    #[test]
    fn numerics_skip_threads() {
        let n1 = Numerics {
            dt_fraction: 0.2,
            skin_m: 2.5e-4,
            threads: 1,
            max_overlap_fraction: 0.05,
        };
        let n2 = Numerics { threads: 8, ..n1 };
        assert_eq!(
            to_canonical_bytes(&n1).unwrap(),
            to_canonical_bytes(&n2).unwrap()
        );
        let n3 = Numerics {
            dt_fraction: 0.21,
            ..n1
        };
        assert_ne!(
            to_canonical_bytes(&n1).unwrap(),
            to_canonical_bytes(&n3).unwrap()
        );
    }
}

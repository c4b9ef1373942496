//! `granrheo lammps export`: the data file parses back to the case's starting state and the
//! deck carries the mapped coefficients; with `lmp` installed the deck also runs (otherwise
//! that part is skipped, saying so).

use super::support::{run, run_tiny, temp_dir, text, tiny};

/// `granrheo lammps ACTION tiny.toml CASE --results RESULTS -o DIR`.
fn lammps(
    action: &str,
    case: &str,
    results: &std::path::Path,
    dir: &std::path::Path,
) -> std::process::Output {
    run(&[
        "lammps",
        action,
        tiny().to_str().unwrap(),
        case,
        "--results",
        results.to_str().unwrap(),
        "-o",
        dir.to_str().unwrap(),
    ])
}

#[test]
fn lammps_export_writes_the_exact_start_and_a_deck_lammps_runs() {
    let dir = temp_dir("lammps");
    run_tiny(&dir, &[]);
    let campaign = granrheo_pipeline::manifest::load_campaign(&tiny()).unwrap();
    let case = &campaign.cases[0];
    let out = dir.join("lmp");
    let o = lammps("export", &case.id, &dir, &out);
    assert!(o.status.success(), "{}", text(&o));

    // The packing the export started from, read through the pipeline.
    let pack_dir = std::fs::read_dir(dir.join("cache-v1/pack"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let table =
        granrheo_pipeline::parquet_io::read_table(&pack_dir.join("packing.parquet")).unwrap();
    let packing = granrheo_pipeline::stages::pack::packing_from_table(&table).unwrap();

    let data = std::fs::read_to_string(out.join("data.lammps")).unwrap();
    let n: usize = data
        .lines()
        .find(|l| l.ends_with(" atoms"))
        .and_then(|l| l.split_whitespace().next()?.parse().ok())
        .unwrap();
    assert_eq!(n, packing.spheres.len());
    let atoms: Vec<Vec<f64>> = data
        .split("Atoms # sphere\n\n")
        .nth(1)
        .unwrap()
        .lines()
        .take_while(|l| !l.is_empty())
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(atoms.len(), n);
    for (row, s) in atoms.iter().zip(&packing.spheres) {
        assert_eq!(row[0] as u32, s.tag + 1);
        let want_type = match s.kind {
            granrheo_sim::SphereKind::Mobile => 1.0,
            granrheo_sim::SphereKind::BottomWall => 2.0,
            granrheo_sim::SphereKind::TopWall => 3.0,
        };
        assert_eq!(row[1], want_type);
        assert_eq!(row[2], 2.0 * s.radius_m, "diameter exact");
        assert_eq!(&row[4..7], &s.pos_m[..], "positions exact");
    }
    let velocities: Vec<Vec<f64>> = data
        .split("Velocities\n\n")
        .nth(1)
        .unwrap()
        .lines()
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(velocities.len(), n);
    // Mobile spheres carry the engine's initial linear profile; walls are at rest here (the
    // deck sets them to ∓U_w/2).
    let spec = case.shear_spec(&packing);
    let (h0, z_mid) = (
        packing.z_top_m - packing.z_bottom_m,
        0.5 * (packing.z_top_m + packing.z_bottom_m),
    );
    for (row, s) in velocities.iter().zip(&packing.spheres) {
        if s.kind == granrheo_sim::SphereKind::Mobile {
            let want = s.vel_m_s[0] + spec.wall_speed_m_s * (s.pos_m[2] - z_mid) / h0;
            assert_eq!(row[1], want);
        }
    }

    let deck = std::fs::read_to_string(out.join("in.granrheo")).unwrap();
    let params = granrheo_pipeline::lammps::deck_parameters(case, &packing).unwrap();
    assert!(deck.contains(&format!("variable nsteps index {}", params.steps)));
    assert!(deck.contains("run ${nsteps}"));
    assert!(deck.contains("pair_style granular"));
    assert!(deck.contains(&format!(
        "hertz/material {:?} {:?} {:?} damping tsuji tangential mindlin {:?} {:?} {:?}",
        params.youngs_pa,
        params.tsuji_restitution,
        params.poisson,
        params.k_t_pa,
        params.x_t,
        case.mu_p
    )));
    // k_t = 8 G/2 and x_t = √(6 G_eff/E_eff) = √2.4 at ν = 0.2.
    let m = case.pack.contact.material;
    assert!(
        (params.k_t_pa - 4.0 * m.youngs_pa / (2.0 * (1.0 + m.poisson))).abs()
            < 1e-6 * params.k_t_pa
    );
    assert!((params.x_t - 2.4f64.sqrt()).abs() < 1e-12);
    assert!(deck.contains("exclude type 2 2 exclude type 3 3"));
    assert!(std::fs::read_to_string(out.join("README.md"))
        .unwrap()
        .contains("Coulomb cap"));

    let lmp = std::process::Command::new("lmp")
        .args([
            "-in",
            "in.granrheo",
            "-var",
            "nsteps",
            "200",
            "-log",
            "none",
        ])
        .current_dir(&out)
        .output();
    match lmp {
        // .ci/run installs LAMMPS where it can and then sets GRANRHEO_REQUIRE_LMP, so that a
        // green CI run has run the deck.
        Err(e) if std::env::var_os("GRANRHEO_REQUIRE_LMP").is_some() => {
            panic!("GRANRHEO_REQUIRE_LMP is set but `lmp` did not start: {e}")
        }
        Err(_) => eprintln!(
            "skipped: running the deck (`lmp` is not installed; `apt-get install lammps`)"
        ),
        Ok(o) => {
            assert!(
                o.status.success(),
                "lmp: {}",
                String::from_utf8_lossy(&o.stdout)
            );
            let log = String::from_utf8_lossy(&o.stdout);
            assert!(!log.contains("ERROR"), "{log}");
            let samples = std::fs::read_to_string(out.join("samples.txt")).unwrap();
            assert!(samples.lines().count() >= 2, "{samples}");
        }
    }

    // `lammps import` reads a samples file through our observe stage. Fed our own run written
    // in the deck's format, it must read exactly what it reads from our cache.
    let shear_dir = std::fs::read_dir(dir.join("cache-v1/shear"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| {
            std::fs::read_to_string(p.join("meta.toml"))
                .unwrap()
                .contains(&case.id)
        })
        .expect("the case's shear entry");
    let t =
        granrheo_pipeline::parquet_io::read_table(&shear_dir.join("timeseries.parquet")).unwrap();
    let col = |n: &str| t.f64s(n).unwrap().to_vec();
    let (time, h, tx, tz, bx, bz) = (
        col("time_s"),
        col("height_m"),
        col("top_force_x_n"),
        col("top_force_z_n"),
        col("bottom_force_x_n"),
        col("bottom_force_z_n"),
    );
    let mut samples = String::from("# time_s height_m top_force_x_n top_force_z_with_load_n bottom_force_x_n bottom_force_z_n\n");
    for i in 0..time.len() {
        // The load LAMMPS adds to the top wall's z force: the importer must not read it.
        samples.push_str(&format!(
            "{:?} {:?} {:?} {:?} {:?} {:?}\n",
            time[i],
            h[i],
            tx[i],
            tz[i] + 123.0,
            bx[i],
            bz[i]
        ));
    }
    let mirror = dir.join("mirror");
    std::fs::create_dir_all(&mirror).unwrap();
    std::fs::write(mirror.join("samples.txt"), samples).unwrap();
    let o = lammps("import", &case.id, &dir, &mirror);
    assert!(o.status.success(), "{}", text(&o));
    let cross: toml::Table = std::fs::read_to_string(mirror.join("crosscheck.toml"))
        .unwrap()
        .parse()
        .unwrap();
    for q in ["mu_eff", "sigma_n_pa", "tau_pa", "inertial_number"] {
        let (a, b) = (
            cross[q]["lammps"].as_float().unwrap(),
            cross[q]["granrheo"].as_float().unwrap(),
        );
        assert!((a - b).abs() <= 1e-12 * b.abs(), "{q}: {a} against {b}");
    }
    // A broken samples file is refused with its line.
    std::fs::write(mirror.join("samples.txt"), "0.0 0.01 1 2 3\n").unwrap();
    let o = lammps("import", &case.id, &dir, &mirror);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("line 1: expected 6 finite numbers"),
        "{}",
        text(&o)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

//! `granrheo snapshot export`: extended XYZ and legacy VTK files parse back to the recorded
//! snapshot (positions, radii, velocities exact; contact counts summing to twice the contacts).

use super::support::{run, run_tiny, temp_dir, text, tiny};

#[test]
fn snapshot_export_writes_xyz_and_vtk_that_parse_back_to_the_snapshot() {
    let dir = temp_dir("viewers");
    run_tiny(&dir, &[]);
    let campaign = granrheo_pipeline::manifest::load_campaign(&tiny()).unwrap();
    let id = &campaign.cases[0].id;
    let out = dir.join("snap");
    let o = run(&[
        "snapshot",
        "export",
        tiny().to_str().unwrap(),
        id,
        "--results",
        dir.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    // The case's shear entry, read through the pipeline.
    let dag = granrheo_pipeline::stages::campaign_dag(&campaign);
    let shear = dag
        .nodes
        .iter()
        .find(|n| n.job == granrheo_pipeline::stages::Job::Shear { case: 0 })
        .unwrap();
    let store = granrheo_pipeline::cache::CacheStore::open(&dir).unwrap();
    let granrheo_pipeline::cache::Lookup::Hit(entry) = store.lookup("shear", &shear.key) else {
        panic!("shear entry cached")
    };
    let frames = granrheo_pipeline::stages::shear::snapshot_frames(
        &entry,
        granrheo_pipeline::stages::shear::FrameParts {
            spheres: true,
            contacts: true,
        },
    )
    .unwrap();
    assert!(!frames.is_empty());
    for (k, frame) in frames.iter().enumerate() {
        let s = &frame.spheres;
        let n = s.tag.len();
        let xyz = std::fs::read_to_string(out.join(format!("{id}_{k:04}.xyz"))).unwrap();
        let mut lines = xyz.lines();
        assert_eq!(lines.next().unwrap().parse::<usize>().unwrap(), n);
        let comment = lines.next().unwrap();
        assert!(comment.contains(
            "Properties=species:S:1:pos:R:3:radius:R:1:velo:R:3:omega:R:3:tag:I:1:contacts:I:1"
        ));
        assert!(comment.contains(&format!("Time={:?}", frame.time_s)));
        let mut contact_sum = 0u64;
        for (i, line) in lines.enumerate() {
            let f: Vec<&str> = line.split_whitespace().collect();
            assert_eq!(f.len(), 13, "{line}");
            let num = |j: usize| f[j].parse::<f64>().unwrap();
            assert_eq!([num(1), num(2), num(3)], s.pos_m[i]);
            assert_eq!(num(4), s.radius_m[i]);
            assert_eq!([num(5), num(6), num(7)], s.vel_m_s[i]);
            assert_eq!([num(8), num(9), num(10)], s.omega_rad_s[i]);
            assert_eq!(f[11].parse::<u32>().unwrap(), s.tag[i]);
            contact_sum += f[12].parse::<u64>().unwrap();
        }
        assert_eq!(contact_sum, 2 * frame.contacts.tag_i.len() as u64);

        let vtk = std::fs::read_to_string(out.join(format!("{id}_{k:04}.vtk"))).unwrap();
        assert!(vtk.starts_with("# vtk DataFile Version 3.0\n"));
        assert!(vtk.contains(&format!("POINTS {n} double\n")));
        assert!(vtk.contains(&format!("VERTICES {n} {}\n", 2 * n)));
        assert!(vtk.contains(&format!("POINT_DATA {n}\n")));
        let points: Vec<[f64; 3]> = vtk
            .split(&format!("POINTS {n} double\n"))
            .nth(1)
            .unwrap()
            .lines()
            .take(n)
            .map(|l| {
                let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
                [v[0], v[1], v[2]]
            })
            .collect();
        assert_eq!(points, s.pos_m);
        for field in [
            "SCALARS radius double 1",
            "VECTORS velocity double",
            "VECTORS omega double",
            "SCALARS kind int 1",
            "SCALARS contacts int 1",
        ] {
            assert!(vtk.contains(field), "{field}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

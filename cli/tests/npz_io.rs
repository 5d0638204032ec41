//! `.npz` output stored (as `numpy.savez`) by default and deflated with `--compress-npz` (issue
//! 24: deflate cost more than the evaluation), the same arrays either way; the flag refused with
//! any other output; and `float64` arrays read the same in C and Fortran order (the C-order ones
//! are taken without a copy).

use crate::util::*;
use ksph::scene::{self, Layout};
use std::collections::BTreeMap;

/// Every entry of a zip archive: its compression method and its bytes, uncompressed.
fn entries(path: &str) -> BTreeMap<String, (zip::CompressionMethod, Vec<u8>)> {
    let mut zip = zip::ZipArchive::new(std::fs::File::open(path).unwrap()).unwrap();
    (0..zip.len())
        .map(|i| {
            let mut entry = zip.by_index(i).unwrap();
            let mut bytes = Vec::new();
            std::io::Read::read_to_end(&mut entry, &mut bytes).unwrap();
            (entry.name().unwrap().to_string(), (entry.compression(), bytes))
        })
        .collect()
}

fn particles(dir: &Dir) -> (String, String) {
    let (pts, dx) = scene::layout(Layout::Jittered, 2, 400, 3);
    let rows: Vec<Vec<f64>> = pts
        .iter()
        .map(|p| vec![p[0], p[1], dx * dx, (3.0 * p[0]).sin() + p[1] * p[1]])
        .collect();
    (
        dir.write("p.csv", csv_text(&["x", "y", "vol", "f"], &rows)),
        fmt(1.5 * dx),
    )
}

#[test]
fn npz_is_stored_by_default_and_deflated_with_compress_npz() {
    let dir = Dir::new("npz-compress");
    let (csv, h) = particles(&dir);
    let (plain, packed) = (dir.path("plain.npz"), dir.path("packed.npz"));
    for (out, more) in [(&plain, &[][..]), (&packed, &["--compress-npz"][..])] {
        let args = [
            &[
                "approx",
                "--particles",
                &csv,
                "--order",
                "2",
                "--kernel",
                "wendland-c4",
                "--h",
                &h,
            ][..],
            &["--out", out],
            more,
        ]
        .concat();
        let run = ksph(&args);
        assert_eq!(run.code, Some(0), "{}", run.stderr);
    }
    let (plain, packed) = (entries(&plain), entries(&packed));
    assert!(
        plain.contains_key("f_xy.npy") && plain.contains_key("status.npy"),
        "{:?}",
        plain.keys()
    );
    assert_eq!(plain.keys().collect::<Vec<_>>(), packed.keys().collect::<Vec<_>>());
    for (name, (method, bytes)) in &plain {
        assert_eq!(*method, zip::CompressionMethod::Stored, "{name}");
        let (packed_method, packed_bytes) = &packed[name];
        assert_eq!(*packed_method, zip::CompressionMethod::Deflated, "{name}");
        assert_eq!(bytes, packed_bytes, "{name}: the same .npy bytes either way");
    }
}

#[test]
fn compress_npz_is_refused_without_a_npz_output() {
    let dir = Dir::new("npz-compress-refused");
    let (csv, h) = particles(&dir);
    let common = [
        "approx",
        "--particles",
        &csv,
        "--order",
        "1",
        "--kernel",
        "wendland-c2",
        "--h",
        &h,
    ];
    let out = dir.path("o.csv");
    let to_csv = ksph(&[&common[..], &["--out", &out, "--compress-npz"]].concat());
    assert_rejected(&to_csv, &["--compress-npz", "o.csv", ".npz"]);
    assert!(!std::path::Path::new(&out).exists());
    let to_stdout = ksph(&[&common[..], &["--compress-npz"]].concat());
    assert_rejected(&to_stdout, &["--compress-npz", "standard output"]);
}

#[test]
fn float64_coordinates_read_alike_in_c_and_fortran_order() {
    use ndarray::ShapeBuilder;
    let dir = Dir::new("npz-order");
    let (pts, dx) = scene::layout(Layout::Jittered, 2, 225, 7);
    let n = pts.len();
    let flat: Vec<f64> = pts.iter().flat_map(|p| [p[0], p[1]]).collect();
    let c_order = ndarray::Array2::from_shape_vec((n, 2), flat).unwrap();
    let mut f_order = ndarray::Array2::<f64>::zeros((n, 2).f());
    f_order.assign(&c_order);
    assert!(!f_order.is_standard_layout());
    let f: Vec<f64> = pts.iter().map(|p| p[0] * p[0] - p[1]).collect();
    let h = fmt(1.5 * dx);
    let mut outputs = Vec::new();
    for (name, coords) in [("c.npz", &c_order), ("f.npz", &f_order)] {
        let path = dir.path(name);
        let mut npz = ndarray_npy::NpzWriter::new(std::fs::File::create(&path).unwrap());
        npz.add_array("coords", coords).unwrap();
        npz.add_array("vol", &ndarray::Array1::from(vec![dx * dx; n])).unwrap();
        npz.add_array("f", &ndarray::Array1::from(f.clone())).unwrap();
        npz.finish().unwrap();
        let run = ksph(&[
            "approx",
            "--particles",
            &path,
            "--order",
            "2",
            "--kernel",
            "wendland-c2",
            "--h",
            &h,
        ]);
        assert_eq!(run.code, Some(0), "{}", run.stderr);
        outputs.push(run.stdout);
    }
    let table = Table::parse(&outputs[0]);
    for (t, p) in pts.iter().enumerate() {
        assert_eq!(table.num(t, "x"), p[0], "row {t}");
        assert_eq!(table.num(t, "y"), p[1], "row {t}");
    }
    assert_eq!(outputs[0], outputs[1]);
}

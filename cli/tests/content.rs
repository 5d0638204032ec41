//! Input files are recognised by content, not by name (issue 20): CSV text named `.hdf5` is read
//! as CSV with a note, random bytes are refused by name with what they are not, an HDF5 file
//! named `.csv` is read as HDF5 (or, in a build without the `hdf5` feature, refused with what to
//! rebuild), a `.npz` named `.csv` is read as `.npz`, and `--targets` likewise.

use crate::util::*;

const CSV: &str = "x,y,f\n0,0,1\n1,0,3\n0,1,2\n1,1,4\n0.5,0.5,2.5\n0.2,0.7,2.1\n0.8,0.3,2.9\n";
const ARGS: [&str; 6] = ["--order", "1", "--kernel", "wendland-c2", "--h", "1.2"];

fn approx(particles: &str, more: &[&str]) -> Run {
    let mut all = vec!["approx", "--particles", particles];
    all.extend_from_slice(&ARGS);
    all.extend_from_slice(more);
    ksph(&all)
}

#[test]
fn csv_text_named_hdf5_is_read_as_csv_with_a_note() {
    let dir = Dir::new("content-csv");
    let named_csv = dir.write("p.csv", CSV);
    let misnamed = dir.write("p.hdf5", CSV);
    let right = approx(&named_csv, &[]);
    let wrong = approx(&misnamed, &[]);
    assert_eq!(right.code, Some(0), "{}", right.stderr);
    assert_eq!(wrong.code, Some(0), "{}", wrong.stderr);
    assert_eq!(wrong.stdout, right.stdout);
    assert!(!right.stderr.contains("the name says"), "{}", right.stderr);
    let note = wrong
        .stderr
        .lines()
        .find(|l| l.contains("the name says"))
        .unwrap_or_default();
    for needle in ["ksph: note: --particles", "p.hdf5", "an HDF5 file", "CSV text"] {
        assert!(note.contains(needle), "{needle:?} missing from {:?}", wrong.stderr);
    }
}

#[test]
fn random_bytes_are_refused_by_name() {
    let dir = Dir::new("content-random");
    // Bytes that are no signature and not UTF-8 (a fixed "random" block: 0x80..0xff repeated).
    let bytes: Vec<u8> = (0..600u32).map(|i| 0x80 + (i * 37 % 128) as u8).collect();
    let path = dir.write("r.hdf5", &bytes);
    let run = approx(&path, &[]);
    assert_rejected(
        &run,
        &[
            "--particles",
            "r.hdf5",
            "not a file ksph can read",
            "no HDF5 signature",
            "80 a5",
        ],
    );
    // And as --targets.
    let p = dir.write("p.csv", CSV);
    let run = approx(&p, &["--targets", &path]);
    assert_rejected(&run, &["--targets", "r.hdf5", "not a file ksph can read"]);
}

#[test]
fn npy_and_npz_named_csv_are_read_by_content() {
    let dir = Dir::new("content-npz");
    let p = dir.write("p.csv", CSV);
    // Targets as a .npy saved under a .csv name, and the same as a real .npy.
    let targets = ndarray::arr2(&[[0.25, 0.5], [0.6, 0.4]]);
    let npy = dir.path("t.npy");
    ndarray_npy::write_npy(&npy, &targets).unwrap();
    let misnamed = dir.path("t.csv");
    std::fs::copy(&npy, &misnamed).unwrap();
    let right = approx(&p, &["--targets", &npy]);
    let wrong = approx(&p, &["--targets", &misnamed]);
    assert_eq!(right.code, Some(0), "{}", right.stderr);
    assert_eq!(wrong.stdout, right.stdout, "{}", wrong.stderr);
    assert!(
        wrong.stderr.contains("--targets") && wrong.stderr.contains("a NumPy .npy file"),
        "{}",
        wrong.stderr
    );
    // Particles in a .npz archive named .csv.
    let npz_path = dir.path("p.npz");
    {
        let file = std::fs::File::create(&npz_path).unwrap();
        let mut npz = ndarray_npy::NpzWriter::new(file);
        let col = |i: usize| -> ndarray::Array1<f64> {
            CSV.lines()
                .skip(1)
                .map(|l| l.split(',').nth(i).unwrap().parse().unwrap())
                .collect()
        };
        npz.add_array("x", &col(0)).unwrap();
        npz.add_array("y", &col(1)).unwrap();
        npz.add_array("f", &col(2)).unwrap();
        npz.finish().unwrap();
    }
    let misnamed = dir.path("q.csv");
    std::fs::copy(&npz_path, &misnamed).unwrap();
    let right = approx(&npz_path, &[]);
    let wrong = approx(&misnamed, &[]);
    assert_eq!(right.code, Some(0), "{}", right.stderr);
    assert_eq!(wrong.stdout, right.stdout, "{}", wrong.stderr);
    assert!(wrong.stderr.contains("a zip archive (.npz)"), "{}", wrong.stderr);
}

/// The committed PySPH file under a `.csv` name: read as HDF5 with the `hdf5` feature; refused
/// without it, with one message saying what to rebuild (whatever the name).
#[test]
fn an_hdf5_file_is_known_by_its_signature() {
    let dir = Dir::new("content-hdf5");
    let data = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/taylor_green_nx30.hdf5");
    let misnamed = dir.path("tg.csv");
    std::fs::copy(data, &misnamed).unwrap();
    for path in [data, misnamed.as_str()] {
        let run = approx(path, &["--fields", "u"]);
        if cfg!(feature = "hdf5") {
            assert_eq!(run.code, Some(0), "{}", run.stderr);
            assert!(run.stdout.starts_with("x,y,u,u_x,u_y,"), "{}", run.stdout);
        } else {
            assert_rejected(
                &run,
                &["an HDF5 file", "built without HDF5", "--features hdf5", "libhdf5-dev"],
            );
        }
    }
}

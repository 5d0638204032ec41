//! `ksph approx` on HDF5 snapshots written here in SWIFT's and GADGET's layouts (periodic boxes,
//! unit attributes, float32 datasets, a vector dataset, GADGET's `MassTable`), and on `.npz`
//! archives: each run must give exactly what the same particles give through a CSV file with
//! volumes `m/ρ` and the smoothing lengths converted by the convention of docs/formats.md
//! (computed here from the library's second moment, independently of the CLI), and the HDF5
//! output must carry the header, the units (a derivative's exponents and factors adjusted) and
//! the run's attributes. Every kind of bad snapshot is refused with one message that names the
//! file, the dataset and the first bad row, and leaves no output behind.

use crate::util::*;
use hdf5::types::{FixedAscii, VarLenUnicode};
use ksph::KernelKind;
use ksph::scene::{self, Layout};
use std::path::Path;

// ---------------------------------------------------------------------------------------------
// Writing snapshots

/// A SWIFT-layout snapshot in memory, written by [`Swift::write`]; the tests spoil one part at a
/// time.
#[derive(Clone)]
pub struct Swift {
    pub dim: usize,
    /// n × 3 (SWIFT stores three coordinates whatever the dimension).
    pub coords: Vec<[f64; 3]>,
    pub masses: Vec<f64>,
    pub densities: Vec<f64>,
    pub smoothing_lengths: Option<Vec<f64>>,
    pub velocities: Vec<[f64; 3]>,
    pub energies: Vec<f64>,
    pub box_size: [f64; 3],
    pub periodic: bool,
    /// Leave this dataset out.
    pub skip: Option<&'static str>,
    /// Write the masses as n × 2 (a 2-D array where one value per particle is expected).
    pub masses_2d: bool,
    /// The masses are read as `f64` (GADGET's `MassTable`), not from a float32 dataset.
    pub masses_f64: bool,
}

/// A fixed-length ASCII string attribute, as SWIFT writes them.
fn ascii_attr(at: &hdf5::Location, name: &str, value: &str) {
    let v: FixedAscii<64> = FixedAscii::from_ascii(value).unwrap();
    at.new_attr::<FixedAscii<64>>()
        .create(name)
        .unwrap()
        .write_scalar(&v)
        .unwrap();
}

fn f64_attr(at: &hdf5::Location, name: &str, values: &[f64]) {
    if values.len() == 1 {
        at.new_attr::<f64>()
            .create(name)
            .unwrap()
            .write_scalar(&values[0])
            .unwrap();
    } else {
        at.new_attr::<f64>()
            .shape(values.len())
            .create(name)
            .unwrap()
            .write_raw(values)
            .unwrap();
    }
}

/// A float32 dataset of one value per particle (SWIFT writes most fields in single precision).
fn f32_dataset(g: &hdf5::Group, name: &str, values: &[f64]) -> hdf5::Dataset {
    let v: Vec<f32> = values.iter().map(|&x| x as f32).collect();
    g.new_dataset_builder().with_data(&v).create(name).unwrap()
}

fn rows3(values: &[[f64; 3]]) -> ndarray::Array2<f64> {
    ndarray::Array2::from_shape_fn((values.len(), 3), |(r, c)| values[r][c])
}

/// The unit attributes SWIFT gives a dataset (`U_L exponent`, …, the CGS factor).
fn swift_units(d: &hdf5::Location, length: f64, mass: f64, time: f64) {
    let (ul, um, ut): (f64, f64, f64) = (3.0857e24, 1.989e43, 3.0857e19);
    for (name, v) in [
        ("U_L exponent", length),
        ("U_M exponent", mass),
        ("U_t exponent", time),
        ("U_I exponent", 0.0),
        ("U_T exponent", 0.0),
        ("a-scale exponent", length),
        ("h-scale exponent", 0.0),
    ] {
        f64_attr(d, name, &[v]);
    }
    let factor = ul.powf(length) * um.powf(mass) * ut.powf(time);
    f64_attr(
        d,
        "Conversion factor to CGS (not including cosmological corrections)",
        &[factor],
    );
}

impl Swift {
    /// Jittered particles in the box `[0, 1] × [0, 0.8] (× [0, 1.2])`, smooth fields, SWIFT's h
    /// (2σ) such that ksph's h is about 1.6 Δx for the Wendland C4 kernel.
    pub fn new(dim: usize, n: usize) -> Swift {
        let (pts, dx) = scene::layout(Layout::Jittered, dim, n, 11);
        let box_size = [1.0, 0.8, 1.2];
        let coords: Vec<[f64; 3]> = pts
            .iter()
            .map(|p| {
                let mut q = [0.0; 3];
                for a in 0..dim {
                    q[a] = p[a] * box_size[a];
                }
                q
            })
            .collect();
        let n = coords.len();
        let gamma = 2.0 / (2.0 * ksph::audit::second_moment(KernelKind::WendlandC4, dim).unwrap().sqrt());
        Swift {
            dim,
            masses: (0..n).map(|i| 1.0 + 0.01 * (i % 7) as f64).collect(),
            densities: coords.iter().map(|p| 2.0 + p[0] + 0.5 * p[1]).collect(),
            smoothing_lengths: Some(vec![1.6 * dx * 2.0 / gamma; n]),
            velocities: coords
                .iter()
                .map(|p| {
                    [
                        1.0 + p[0] * p[1],
                        p[0] - 2.0 * p[1],
                        if dim == 3 { p[2] * p[2] } else { 0.0 },
                    ]
                })
                .collect(),
            energies: coords.iter().map(|p| 3.0 + p[0] * p[0] - p[1]).collect(),
            coords,
            box_size,
            periodic: true,
            skip: None,
            masses_2d: false,
            masses_f64: false,
        }
    }

    pub fn write(&self, path: &str) {
        let f = h5::create(path);
        let header = f.create_group("Header").unwrap();
        f64_attr(&header, "BoxSize", &self.box_size);
        // SWIFT writes the dimension as a double.
        f64_attr(&header, "Dimension", &[self.dim as f64]);
        f64_attr(&header, "Time", &[0.25]);
        ascii_attr(&header, "Code", "SWIFT");
        let units = f.create_group("Units").unwrap();
        f64_attr(&units, "Unit length in cgs (U_L)", &[3.0857e24]);
        f64_attr(&units, "Unit mass in cgs (U_M)", &[1.989e43]);
        let parameters = f.create_group("Parameters").unwrap();
        ascii_attr(
            &parameters,
            "InitialConditions:periodic",
            if self.periodic { "1" } else { "0" },
        );
        let g = f.create_group("PartType0").unwrap();
        let skip = |name: &str| self.skip == Some(name);
        if !skip("Coordinates") {
            let d = g
                .new_dataset_builder()
                .with_data(&rows3(&self.coords))
                .create("Coordinates")
                .unwrap();
            swift_units(&d, 1.0, 0.0, 0.0);
        }
        if !skip("Masses") {
            if self.masses_2d {
                let m = ndarray::Array2::from_shape_fn((self.masses.len(), 2), |(r, _)| self.masses[r]);
                g.new_dataset_builder().with_data(&m).create("Masses").unwrap();
            } else {
                f32_dataset(&g, "Masses", &self.masses);
            }
        }
        if !skip("Densities") {
            let d = f32_dataset(&g, "Densities", &self.densities);
            swift_units(&d, -3.0, 1.0, 0.0);
        }
        if let Some(h) = &self.smoothing_lengths {
            f32_dataset(&g, "SmoothingLengths", h);
        }
        let v: Vec<f32> = self.velocities.iter().flatten().map(|&x| x as f32).collect();
        let v = ndarray::Array2::from_shape_vec((self.velocities.len(), 3), v).unwrap();
        let d = g.new_dataset_builder().with_data(&v).create("Velocities").unwrap();
        swift_units(&d, 1.0, 0.0, -1.0);
        let d = f32_dataset(&g, "InternalEnergies", &self.energies);
        swift_units(&d, 2.0, 0.0, -2.0);
    }

    /// The same particles as a CSV: coordinates, `vol = m/ρ`, `h` converted with `factor`, the
    /// fields — every number as the `f64` the CLI reads from the float32 datasets.
    pub fn csv(&self, factor: f64, fields: &[&str]) -> String {
        let f32s = |v: f64| v as f32 as f64;
        let axes = ["x", "y", "z"];
        let mut header: Vec<&str> = axes[..self.dim].to_vec();
        header.extend(["vol", "h"]);
        header.extend_from_slice(fields);
        let h = self.smoothing_lengths.as_ref().unwrap();
        let rows: Vec<Vec<f64>> = (0..self.coords.len())
            .map(|i| {
                let mut r: Vec<f64> = self.coords[i][..self.dim].to_vec();
                let m = if self.masses_f64 {
                    self.masses[i]
                } else {
                    f32s(self.masses[i])
                };
                r.push(m / f32s(self.densities[i]));
                r.push(f32s(h[i]) * factor);
                for f in fields {
                    r.push(match *f {
                        "Velocities_x" => f32s(self.velocities[i][0]),
                        "Velocities_y" => f32s(self.velocities[i][1]),
                        "Velocities_z" => f32s(self.velocities[i][2]),
                        "InternalEnergies" => f32s(self.energies[i]),
                        other => panic!("no field {other}"),
                    });
                }
                r
            })
            .collect();
        csv_text(&header, &rows)
    }
}

/// ksph's h per SWIFT smoothing length for `kernel`: the same σ (h_SWIFT = 2σ), from the
/// library's second moment `μ₂` (σ² = μ₂ h²), written as the CLI's docs state it.
fn swift_factor(kernel: KernelKind, dim: usize) -> f64 {
    1.0 / (2.0 * ksph::audit::second_moment(kernel, dim).unwrap().sqrt())
}

/// A GADGET-layout snapshot: cubic `BoxSize`, `MassTable` for type 0 and no `Masses` dataset,
/// `Density`, `SmoothingLength` (the support radius), `/Config` with `PERIODIC`.
/// The side of the cubic GADGET box around `s`'s box.
fn gadget_side(s: &Swift) -> f64 {
    s.box_size[..s.dim].iter().copied().fold(0.0, f64::max)
}

fn write_gadget(path: &str, s: &Swift, mass: f64) {
    let f = h5::create(path);
    let header = f.create_group("Header").unwrap();
    // GADGET's box is a cube: the side that holds every particle of the test's box.
    f64_attr(&header, "BoxSize", &[gadget_side(s)]);
    f64_attr(&header, "MassTable", &[mass, 0.0, 0.0, 0.0, 0.0, 0.0]);
    f64_attr(&header, "Time", &[1.5]);
    header
        .new_attr::<i32>()
        .shape(6)
        .create("NumPart_ThisFile")
        .unwrap()
        .write_raw(&[s.coords.len() as i32, 0, 0, 0, 0, 0])
        .unwrap();
    let config = f.create_group("Config").unwrap();
    f64_attr(&config, "PERIODIC", &[1.0]);
    let parameters = f.create_group("Parameters").unwrap();
    f64_attr(&parameters, "UnitLength_in_cm", &[3.085678e21]);
    let g = f.create_group("PartType0").unwrap();
    let d = g
        .new_dataset_builder()
        .with_data(&rows3(&s.coords))
        .create("Coordinates")
        .unwrap();
    f64_attr(&d, "length_scaling", &[1.0]);
    f64_attr(&d, "a_scaling", &[1.0]);
    f64_attr(&d, "h_scaling", &[-1.0]);
    f64_attr(&d, "to_cgs", &[3.085678e21]);
    f32_dataset(&g, "Density", &s.densities);
    f32_dataset(&g, "SmoothingLength", s.smoothing_lengths.as_ref().unwrap());
    let d = f32_dataset(&g, "InternalEnergy", &s.energies);
    f64_attr(&d, "velocity_scaling", &[2.0]);
    f64_attr(&d, "length_scaling", &[0.0]);
    f64_attr(&d, "a_scaling", &[0.0]);
    f64_attr(&d, "h_scaling", &[0.0]);
    f64_attr(&d, "to_cgs", &[1e10]);
}

fn approx_out(args: &[&str]) -> Run {
    let mut all = vec!["approx"];
    all.extend_from_slice(args);
    ksph(&all)
}

fn read_f64(file: &hdf5::File, path: &str) -> Vec<f64> {
    file.dataset(path).unwrap().read_raw::<f64>().unwrap()
}

fn attr_f64(at: &hdf5::Location, name: &str) -> f64 {
    at.attr(name).unwrap().read_scalar::<f64>().unwrap()
}

fn attr_text(at: &hdf5::Location, name: &str) -> String {
    at.attr(name)
        .unwrap()
        .read_scalar::<VarLenUnicode>()
        .unwrap()
        .to_string()
}

/// SWIFT's filters: the lossy scale-offset filter (`DScale` with 3 decimal digits, as SWIFT's
/// `DScale3` compression writes it), shuffle, deflate, and the Fletcher-32 checksum.
#[test]
fn swift_compressed_datasets_are_decoded() {
    let dir = Dir::new("swift-filters");
    let s = Swift::new(2, 400);
    let snap = dir.path("snap.hdf5");
    s.write(&snap);
    {
        // Rewrite the densities and the energies compressed, in double precision.
        let f = h5::open_rw(&snap);
        let g = f.group("PartType0").unwrap();
        g.unlink("Densities").unwrap();
        g.new_dataset_builder()
            .with_data(s.densities.as_slice())
            .chunk(100)
            .scale_offset(hdf5::filters::ScaleOffset::FloatDScale(3))
            .shuffle()
            .deflate(4)
            .create("Densities")
            .unwrap();
        // (The crate refuses a checksum after a lossy filter, so the lossless one gets it.)
        g.unlink("InternalEnergies").unwrap();
        g.new_dataset_builder()
            .with_data(s.energies.as_slice())
            .chunk(100)
            .shuffle()
            .deflate(4)
            .fletcher32()
            .create("InternalEnergies")
            .unwrap();
    }
    // What the library decodes, read back by the test itself.
    let f = h5::open(&snap);
    let rho = read_f64(&f, "PartType0/Densities");
    let u = read_f64(&f, "PartType0/InternalEnergies");
    let filters = f.dataset("PartType0/Densities").unwrap().filters();
    assert_eq!(filters.len(), 3, "{filters:?}");
    assert_eq!(f.dataset("PartType0/InternalEnergies").unwrap().filters().len(), 3);
    assert!(
        rho.iter().zip(&s.densities).any(|(a, b)| a != b),
        "lossy: the values changed"
    );
    assert!(
        rho.iter()
            .zip(&s.densities)
            .all(|(a, b)| (a - b).abs() <= 0.5e-3 + 1e-12),
        "to 3 decimals"
    );
    drop(f);
    let mut decoded = s.clone();
    decoded.densities = rho;
    decoded.energies = u;
    let kernel = KernelKind::WendlandC4;
    // The CSV of the decoded values (float32 masses and h; the decoded doubles as they are).
    let csv = decoded.csv(swift_factor(kernel, 2), &["InternalEnergies"]);
    let f32s = |v: f64| v as f32 as f64;
    let fixed: String = {
        let mut lines = csv.lines();
        let mut out = lines.next().unwrap().to_string() + "\n";
        for (i, line) in lines.enumerate() {
            let mut cells: Vec<String> = line.split(',').map(str::to_string).collect();
            cells[2] = fmt(f32s(decoded.masses[i]) / decoded.densities[i]);
            cells[4] = fmt(decoded.energies[i]);
            out += &(cells.join(",") + "\n");
        }
        out
    };
    let csv = dir.write("p.csv", fixed);
    let common = ["--order", "2", "--kernel", "wendland-c4"];
    // (The box as open on both sides: this test is about decoding; the header's box is tested below.)
    let a = approx_out(
        &[
            &["--particles", &snap, "--fields", "InternalEnergies", "--no-periodic"][..],
            &common,
        ]
        .concat(),
    );
    let b = approx_out(&[&["--particles", &csv][..], &common].concat());
    assert_eq!(a.code, Some(0), "{}", a.stderr);
    assert_eq!(a.stdout, b.stdout);
}

/// The files in `dir`, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

// ---------------------------------------------------------------------------------------------
// SWIFT

#[test]
fn swift_snapshot_equals_the_csv_with_m_over_rho_and_h_from_2_sigma() {
    for dim in [2, 3] {
        let dir = Dir::new("swift");
        let s = Swift::new(dim, if dim == 2 { 400 } else { 1000 });
        let snap = dir.path("snap.hdf5");
        s.write(&snap);
        let kernel = KernelKind::WendlandC4;
        let mut fields = vec!["Velocities_x", "Velocities_y"];
        if dim == 3 {
            fields.push("Velocities_z");
        }
        fields.push("InternalEnergies");
        let csv = dir.write("p.csv", s.csv(swift_factor(kernel, dim), &fields));
        let common = ["--order", "2", "--kernel", "wendland-c4"];
        // The header says the box is periodic: without a flag the snapshot's run wraps around
        // [0, BoxSize], as the CSV's does with the box given by the flags.
        let corner = |v: &[f64]| v[..dim].iter().map(|x| x.to_string()).collect::<Vec<_>>().join(",");
        let flags_box = format!("{}:{}", corner(&[0.0; 3]), corner(&s.box_size));
        let from_snap = approx_out(
            &[
                &["--particles", &snap, "--fields", "Velocities,InternalEnergies"][..],
                &common,
            ]
            .concat(),
        );
        let from_csv = approx_out(&[&["--particles", &csv, "--periodic", "--box", &flags_box][..], &common].concat());
        assert_eq!(from_snap.code, Some(0), "{}", from_snap.stderr);
        assert_eq!(from_csv.code, Some(0), "{}", from_csv.stderr);
        // `--periodic` alone takes the header's box; `--no-periodic` treats it as open.
        let periodic_alone = approx_out(
            &[
                &[
                    "--particles",
                    &snap,
                    "--fields",
                    "Velocities,InternalEnergies",
                    "--periodic",
                ][..],
                &common,
            ]
            .concat(),
        );
        assert_eq!(periodic_alone.stdout, from_snap.stdout, "d = {dim}");
        let open_snap = approx_out(
            &[
                &[
                    "--particles",
                    &snap,
                    "--fields",
                    "Velocities,InternalEnergies",
                    "--no-periodic",
                ][..],
                &common,
            ]
            .concat(),
        );
        let open_csv = approx_out(&[&["--particles", &csv][..], &common].concat());
        assert_eq!(open_snap.code, Some(0), "{}", open_snap.stderr);
        assert_eq!(open_snap.stdout, open_csv.stdout, "d = {dim}");
        assert_ne!(
            open_snap.stdout, from_snap.stdout,
            "the wrap changes the targets at the faces"
        );
        // A 2-D run's third velocity component (all zero) is dropped; the header has the
        // components in axis order.
        assert!(from_snap.stdout.starts_with(&format!("{},", ["x,y", "x,y,z"][dim - 2])));
        assert_eq!(
            from_snap.stdout.contains("Velocities_z"),
            dim == 3,
            "{}",
            &from_snap.stdout[..200]
        );
        assert_eq!(from_snap.stdout, from_csv.stdout, "d = {dim}");
        assert!(from_snap.stdout.lines().skip(1).filter(|l| l.ends_with(",ok")).count() > 0);
        // The conversion is said, with its factor.
        assert!(
            from_snap.stderr.contains("SmoothingLengths")
                && from_snap.stderr.contains("twice the kernel's standard deviation"),
            "{}",
            from_snap.stderr
        );
    }
}

#[test]
fn swift_hdf5_output_carries_header_units_and_run_attributes() {
    let dir = Dir::new("swift-out");
    let s = Swift::new(3, 1000);
    let snap = dir.path("snap.hdf5");
    s.write(&snap);
    let out = dir.path("o.h5");
    let run = approx_out(&[
        "--particles",
        &snap,
        "--fields",
        "Densities,Velocities",
        "--order",
        "2",
        "--kernel",
        "wendland-c4",
        "--out",
        &out,
        // ρ = 2 + x + y/2 below is not periodic: it is reproduced in the open box only.
        "--no-periodic",
    ]);
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    assert!(run.stdout.is_empty());
    assert_eq!(listing(&dir.0), ["o.h5", "snap.hdf5"], "no temporary file left");
    let f = h5::open(&out);
    assert_eq!(attr_text(&f, "kernel"), "wendland-c4");
    assert_eq!(attr_text(&f, "order"), "2");
    assert_eq!(attr_text(&f, "source_format"), "swift");
    assert_eq!(attr_text(&f, "particle_type"), "PartType0");
    assert!(attr_text(&f, "h_convention").contains("twice the kernel's standard deviation"));
    assert!(
        attr_text(&f, "periodic").starts_with("no: the header says the box is periodic"),
        "{}",
        attr_text(&f, "periodic")
    );
    assert_eq!(attr_text(&f, "box_size"), "1, 0.8, 1.2");
    assert!(attr_text(&f, "status_counts").starts_with("1000 targets: "));
    // The source's header and units, carried over.
    let header = f.group("Header").unwrap();
    assert_eq!(
        header.attr("BoxSize").unwrap().read_raw::<f64>().unwrap(),
        vec![1.0, 0.8, 1.2]
    );
    assert_eq!(
        f.group("Units")
            .unwrap()
            .attr("Unit length in cgs (U_L)")
            .unwrap()
            .read_scalar::<f64>()
            .unwrap(),
        3.0857e24
    );
    // Datasets named after the fields and their derivatives, with the statuses.
    let g = f.group("PartType0").unwrap();
    let rho = read_f64(&f, "PartType0/Densities");
    let rho_x = g.dataset("Densities_x").unwrap();
    assert_eq!(rho.len(), 1000);
    assert_eq!(g.dataset("Coordinates").unwrap().shape(), vec![1000, 3]);
    for name in ["Velocities_x_y", "Velocities_z_zz", "rcond", "status"] {
        assert!(g.link_exists(name), "{name}");
    }
    // ρ = 2 + x + y/2 is reproduced by order 2 (float32 in the file, so to float32 digits).
    let status = g.dataset("status").unwrap().read_raw::<u8>().unwrap();
    let coords = read_f64(&f, "PartType0/Coordinates");
    for (t, &st) in status.iter().enumerate() {
        if st == 0 {
            let want = 2.0 + coords[3 * t] + 0.5 * coords[3 * t + 1];
            assert!((rho[t] - want).abs() < 1e-5 * want, "row {t}: {} vs {want}", rho[t]);
        } else {
            assert!(rho[t].is_nan(), "no data is NaN, row {t}");
        }
    }
    // Units: ρ is U_M U_L^-3 a^-3; its x-derivative U_M U_L^-4 a^-4, the factor / U_L.
    assert_eq!(attr_f64(&rho_x, "U_L exponent"), -4.0);
    assert_eq!(attr_f64(&rho_x, "U_M exponent"), 1.0);
    assert_eq!(attr_f64(&rho_x, "a-scale exponent"), -4.0);
    let factor = attr_f64(
        &g.dataset("Densities").unwrap(),
        "Conversion factor to CGS (not including cosmological corrections)",
    );
    let dfactor = attr_f64(
        &rho_x,
        "Conversion factor to CGS (not including cosmological corrections)",
    );
    assert_eq!(dfactor, factor / 3.0857e24);
    let vxy = g.dataset("Velocities_x_xy").unwrap();
    assert_eq!(attr_f64(&vxy, "U_L exponent"), 1.0 - 2.0);
    assert_eq!(attr_f64(&vxy, "U_t exponent"), -1.0);
    assert!(attr_text(&vxy, "Description").contains("∂²/∂x∂y"));
}

// ---------------------------------------------------------------------------------------------
// GADGET

#[test]
fn gadget_snapshot_uses_the_mass_table_and_h_as_the_support_radius() {
    let dir = Dir::new("gadget");
    let s = Swift::new(3, 1000);
    let snap = dir.path("snap_000.hdf5");
    let mass = 0.002;
    write_gadget(&snap, &s, mass);
    let kernel = KernelKind::QuinticSpline;
    // GADGET's h is the support radius: ksph's h = H / R.
    let factor = 1.0 / kernel.support_radius();
    let mut with_mass = s.clone();
    with_mass.masses = vec![mass; s.coords.len()];
    with_mass.masses_f64 = true;
    let csv = dir.write("p.csv", with_mass.csv(factor, &["InternalEnergies"]));
    let common = ["--order", "2", "--kernel", "quintic-spline"];
    let from_snap = approx_out(&[&["--particles", &snap, "--fields", "InternalEnergy"][..], &common].concat());
    // GADGET's `PERIODIC` option: the header's cube is wrapped, as the flags wrap the CSV's.
    let side = gadget_side(&s);
    let cube = format!("0,0,0:{side},{side},{side}");
    let from_csv = approx_out(&[&["--particles", &csv, "--periodic", "--box", &cube][..], &common].concat());
    assert_eq!(from_snap.code, Some(0), "{}", from_snap.stderr);
    assert_eq!(
        from_snap.stdout,
        from_csv.stdout.replacen("InternalEnergies", "InternalEnergy", 100),
        "the GADGET file and its CSV differ"
    );
    assert!(from_snap.stderr.contains("support radius"), "{}", from_snap.stderr);

    // The box and periodicity from the header, the units of a derivative (GADGET-4 scalings).
    let out = dir.path("o.h5");
    let run = approx_out(
        &[
            &["--particles", &snap, "--fields", "InternalEnergy", "--out", &out][..],
            &common,
        ]
        .concat(),
    );
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    let f = h5::open(&out);
    assert_eq!(attr_text(&f, "source_format"), "gadget");
    assert_eq!(attr_text(&f, "box_size"), "1.2, 1.2, 1.2");
    assert!(
        attr_text(&f, "periodic").starts_with("yes: searches wrap around the header's periodic box"),
        "{}",
        attr_text(&f, "periodic")
    );
    let d = f.dataset("PartType0/InternalEnergy_yy").unwrap();
    assert_eq!(attr_f64(&d, "length_scaling"), -2.0);
    assert_eq!(attr_f64(&d, "velocity_scaling"), 2.0);
    assert_eq!(attr_f64(&d, "a_scaling"), -2.0);
    assert_eq!(attr_f64(&d, "h_scaling"), 2.0);
    assert_eq!(attr_f64(&d, "to_cgs"), 1e10 / (3.085678e21f64 * 3.085678e21));
}

/// GADGET-2 does not record TWODIMS (no `/Config` group) and stores three coordinates per
/// particle: a 2-D run (every z = 0) is read as 2-D, with a note naming why, and equals its CSV.
#[test]
fn a_gadget2_file_of_a_2d_run_is_read_as_2d_with_a_note() {
    let dir = Dir::new("gadget2-2d");
    let s = Swift::new(2, 400);
    let snap = dir.path("snap_2d.hdf5");
    let mass = 0.002;
    write_gadget(&snap, &s, mass);
    h5::open_rw(&snap).unlink("Config").unwrap();
    let kernel = KernelKind::QuinticSpline;
    let mut with_mass = s.clone();
    with_mass.masses = vec![mass; s.coords.len()];
    with_mass.masses_f64 = true;
    let csv = dir.write(
        "p.csv",
        with_mass.csv(1.0 / kernel.support_radius(), &["InternalEnergies"]),
    );
    let common = ["--order", "2", "--kernel", "quintic-spline"];
    let from_snap = approx_out(&[&["--particles", &snap, "--fields", "InternalEnergy"][..], &common].concat());
    let from_csv = approx_out(&[&["--particles", &csv][..], &common].concat());
    assert_eq!(from_snap.code, Some(0), "{}", from_snap.stderr);
    assert!(
        from_snap.stderr.contains("snap_2d.hdf5: read as 2-D")
            && from_snap.stderr.contains("no /Config group")
            && from_snap.stderr.contains("same z coordinate"),
        "{}",
        from_snap.stderr
    );
    assert_eq!(
        from_snap.stdout,
        from_csv.stdout.replacen("InternalEnergies", "InternalEnergy", 100),
        "the 2-D GADGET-2 file and its CSV differ"
    );
}

// ---------------------------------------------------------------------------------------------
// .npz in and out

#[test]
fn npz_particles_equal_the_csv_and_npz_output_holds_the_columns() {
    let dir = Dir::new("npz");
    let (pts, dx) = scene::layout(Layout::Jittered, 2, 225, 5);
    let n = pts.len();
    let x: Vec<f64> = pts.iter().map(|p| p[0]).collect();
    let y: Vec<f64> = pts.iter().map(|p| p[1]).collect();
    let m: Vec<f64> = (0..n).map(|i| dx * dx * (1.0 + 0.1 * (i % 3) as f64)).collect();
    let rho: Vec<f64> = (0..n).map(|i| 1.0 + 0.1 * (i % 3) as f64).collect();
    let f: Vec<f64> = pts.iter().map(|p| 1.0 + p[0] - 2.0 * p[1] * p[1]).collect();
    // A vector array n × 2, written as float32.
    let w = ndarray::Array2::from_shape_fn((n, 2), |(r, c)| (pts[r][c] * 3.0) as f32);
    let path = dir.path("p.npz");
    {
        let mut npz = ndarray_npy::NpzWriter::new(std::fs::File::create(&path).unwrap());
        for (name, a) in [("x", &x), ("y", &y), ("m", &m), ("rho", &rho), ("f", &f)] {
            npz.add_array(name, &ndarray::Array1::from(a.clone())).unwrap();
        }
        npz.add_array("w", &w).unwrap();
        npz.finish().unwrap();
    }
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|i| vec![x[i], y[i], m[i] / rho[i], f[i], w[[i, 0]] as f64, w[[i, 1]] as f64])
        .collect();
    let csv = dir.write("p.csv", csv_text(&["x", "y", "vol", "f", "w_x", "w_y"], &rows));
    let h = fmt(1.5 * dx);
    let common = ["--order", "2", "--kernel", "wendland-c2", "--h", &h];
    let a = approx_out(&[&["--particles", &path][..], &common].concat());
    let b = approx_out(&[&["--particles", &csv][..], &common].concat());
    assert_eq!(a.code, Some(0), "{}", a.stderr);
    assert_eq!(a.stdout, b.stdout);

    let out = dir.path("o.npz");
    let run = approx_out(
        &[
            &[
                "--particles",
                &path,
                "--fields",
                "f",
                "--derivs",
                "gradient",
                "--out",
                &out,
            ][..],
            &common,
        ]
        .concat(),
    );
    assert_eq!(run.code, Some(0), "{}", run.stderr);
    let mut npz = ndarray_npy::NpzReader::new(std::fs::File::open(&out).unwrap()).unwrap();
    let mut names = npz.names().unwrap();
    names.sort();
    assert_eq!(
        names,
        [
            "attributes_json",
            "f_x",
            "f_x_err",
            "f_y",
            "f_y_err",
            "fit_ratio",
            "lambda",
            "rcond",
            "status",
            "x",
            "y"
        ]
    );
    let fx: ndarray::Array1<f64> = npz.by_name("f_x").unwrap();
    let fy: ndarray::Array1<f64> = npz.by_name("f_y").unwrap();
    let status: ndarray::Array1<u8> = npz.by_name("status").unwrap();
    let table = Table::parse(
        &approx_out(
            &[
                &["--particles", &path, "--fields", "f", "--derivs", "gradient"][..],
                &common,
            ]
            .concat(),
        )
        .stdout,
    );
    for t in 0..n {
        let ok = table.status(t) == "ok";
        assert_eq!(status[t] == 0, ok, "row {t}");
        if ok {
            assert_eq!(fx[t], table.num(t, "f_x"));
            assert_eq!(fy[t], table.num(t, "f_y"));
        } else {
            assert!(fx[t].is_nan() && fy[t].is_nan(), "no data is NaN");
        }
    }
    let json: ndarray::Array1<u8> = npz.by_name("attributes_json").unwrap();
    let meta: serde_json::Value = serde_json::from_slice(json.as_slice().unwrap()).unwrap();
    assert_eq!(meta["kernel"], "wendland-c2");
    assert_eq!(meta["source_format"], "npz");
    assert!(
        meta["status_codes"]
            .as_str()
            .unwrap()
            .starts_with("0 ok, 1 too_few_neighbors")
    );
}

#[test]
fn npy_and_npz_targets() {
    let dir = Dir::new("npy-targets");
    let (p, _, dx) = {
        let (pts, dx) = scene::layout(Layout::Jittered, 2, 144, 7);
        let rows: Vec<Vec<f64>> = pts.iter().map(|p| vec![p[0], p[1], p[0] * p[1]]).collect();
        (dir.write("p.csv", csv_text(&["x", "y", "f"], &rows)), pts, dx)
    };
    let targets = [[0.3, 0.4], [0.5, 0.5], [0.7, 0.2]];
    let npy = dir.path("t.npy");
    ndarray_npy::write_npy(&npy, &ndarray::Array2::from_shape_fn((3, 2), |(r, c)| targets[r][c])).unwrap();
    let csv = dir.write(
        "t.csv",
        csv_text(&["x", "y"], &targets.iter().map(|t| t.to_vec()).collect::<Vec<_>>()),
    );
    let h = fmt(1.5 * dx);
    let common = ["--particles", &p, "--order", "1", "--kernel", "wendland-c2", "--h", &h];
    let a = approx_out(&[&common[..], &["--targets", &npy]].concat());
    let b = approx_out(&[&common[..], &["--targets", &csv]].concat());
    assert_eq!(a.code, Some(0), "{}", a.stderr);
    assert_eq!(a.stdout, b.stdout);
    // A 3-D .npy for 2-D particles is refused, naming both files.
    let bad = dir.path("t3.npy");
    ndarray_npy::write_npy(&bad, &ndarray::Array2::<f64>::zeros((2, 3))).unwrap();
    assert_rejected(
        &approx_out(&[&common[..], &["--targets", &bad]].concat()),
        &["t3.npy", "p.csv"],
    );
}

// ---------------------------------------------------------------------------------------------
// Bad snapshots: exit 2, one message naming the file, the dataset and the first bad row

#[test]
fn bad_snapshots_are_refused_with_the_dataset_and_row() {
    let dir = Dir::new("bad-swift");
    let good = Swift::new(2, 100);
    /// A name, how to spoil the snapshot, what the message must say, the fields asked for.
    type Case = (&'static str, Box<dyn Fn(&mut Swift)>, Vec<&'static str>, &'static str);
    let cases: Vec<Case> = vec![
        (
            "no-densities",
            Box::new(|s: &mut Swift| s.skip = Some("Densities")),
            vec!["/PartType0", "no dataset \"Densities\"", "Masses"],
            "Densities",
        ),
        (
            "zero-mass",
            Box::new(|s: &mut Swift| s.masses[17] = 0.0),
            vec!["dataset /PartType0/Masses, row 17", "mass 0"],
            "Densities",
        ),
        (
            "negative-density",
            Box::new(|s: &mut Swift| s.densities[5] = -1.0),
            vec!["dataset /PartType0/Densities, row 5", "density -1"],
            "Densities",
        ),
        (
            "short-density",
            Box::new(|s: &mut Swift| {
                s.densities.pop();
            }),
            vec!["dataset /PartType0/Densities", "rows, but the coordinates have"],
            "Densities",
        ),
        (
            "nan-velocity",
            Box::new(|s: &mut Swift| s.velocities[3][1] = f64::NAN),
            vec!["dataset /PartType0/Velocities, row 3, column 1", "NaN"],
            "Velocities",
        ),
        (
            "inf-coordinate",
            Box::new(|s: &mut Swift| s.coords[42][0] = f64::INFINITY),
            vec!["dataset /PartType0/Coordinates, row 42, column 0", "inf"],
            "Densities",
        ),
        (
            "zero-h",
            Box::new(|s: &mut Swift| s.smoothing_lengths.as_mut().unwrap()[9] = 0.0),
            vec!["dataset /PartType0/SmoothingLengths, row 9", "smoothing length 0"],
            "Densities",
        ),
        (
            // The header says periodic: a particle outside [0, BoxSize] is refused at its row,
            // with the way out.
            "outside-the-header-box",
            Box::new(|s: &mut Swift| s.coords[7][1] = 0.9),
            vec![
                "row 7 (y)",
                "outside the periodic box [0, 0.8]",
                "BoxSize 1, 0.8",
                "--no-periodic",
            ],
            "Densities",
        ),
        (
            "masses-2d",
            Box::new(|s: &mut Swift| s.masses_2d = true),
            vec!["dataset /PartType0/Masses", "one value per particle", "[100, 2]"],
            "Densities",
        ),
    ];
    for (name, spoil, needles, fields) in cases {
        let mut s = good.clone();
        spoil(&mut s);
        let snap = dir.path(&format!("{name}.hdf5"));
        s.write(&snap);
        let out = dir.path(&format!("{name}.h5"));
        let run = approx_out(&[
            "--particles",
            &snap,
            "--fields",
            fields,
            "--order",
            "1",
            "--kernel",
            "wendland-c2",
            "--out",
            &out,
        ]);
        let mut all = needles.clone();
        all.push(&snap);
        assert_rejected(&run, &all);
        assert!(!Path::new(&out).exists(), "{name}: no output");
    }
    // Missing group and field, and no --fields for HDF5: the message lists what is there.
    let snap = dir.path("good.hdf5");
    good.write(&snap);
    let base = ["--particles", snap.as_str(), "--order", "1", "--kernel", "wendland-c2"];
    let with = |extra: &[&str]| approx_out(&[&base[..], extra].concat());
    assert_rejected(
        &with(&["--fields", "Densities", "--type", "PartType3"]),
        &["good.hdf5", "no group /PartType3", "\"PartType0\""],
    );
    assert_rejected(
        &with(&["--fields", "Pressures"]),
        &["good.hdf5", "no dataset \"Pressures\"", "\"InternalEnergies\""],
    );
    assert_rejected(&with(&[]), &["good.hdf5", "--fields", "\"Velocities\""]);
    // Nothing but temporary-free inputs in the folder.
    assert!(
        listing(&dir.0).iter().all(|f| f.ends_with(".hdf5")),
        "{:?}",
        listing(&dir.0)
    );
}

#[test]
fn unknown_formats_are_refused() {
    let dir = Dir::new("unknown-format");
    // An HDF5 file of no known layout.
    let path = dir.path("other.h5");
    {
        let f = h5::create(&path);
        f.create_group("Stuff").unwrap();
    }
    let run = approx_out(&[
        "--particles",
        &path,
        "--order",
        "1",
        "--kernel",
        "wendland-c2",
        "--h",
        "0.1",
    ]);
    assert_rejected(&run, &["other.h5", "no layout ksph knows", "\"Stuff\"", "--format"]);
    // Particles in a .npy (no names).
    let npy = dir.path("p.npy");
    ndarray_npy::write_npy(&npy, &ndarray::Array2::<f64>::zeros((4, 3))).unwrap();
    let run = approx_out(&[
        "--particles",
        &npy,
        "--order",
        "1",
        "--kernel",
        "wendland-c2",
        "--h",
        "0.1",
    ]);
    assert_rejected(&run, &["p.npy", ".npz"]);
    // A format ksph does not have: clap's usage error, exit 2, naming the possible values.
    let run = approx_out(&[
        "--particles",
        &npy,
        "--format",
        "tipsy",
        "--order",
        "1",
        "--kernel",
        "wendland-c2",
    ]);
    assert_eq!(run.code, Some(2));
    assert!(run.stdout.is_empty());
    assert!(
        run.stderr.contains("tipsy") && run.stderr.contains("swift"),
        "{}",
        run.stderr
    );
}

#[test]
fn a_failure_after_the_output_is_opened_leaves_nothing() {
    let dir = Dir::new("atomic");
    let mut s = Swift::new(2, 100);
    s.smoothing_lengths = None;
    let snap = dir.path("snap.hdf5");
    s.write(&snap);
    let out = dir.path("g.h5");
    // The output is opened before the work; the picture's folder does not exist, which fails after.
    let run = approx_out(&[
        "--particles",
        &snap,
        "--fields",
        "Densities",
        "--order",
        "1",
        "--kernel",
        "wendland-c2",
        "--h",
        "0.2",
        "--grid",
        "8x8",
        "--out",
        &out,
        "--image",
        &dir.path("no/such/m.png"),
    ]);
    assert_rejected(&run, &["cannot write", "m.png", "does not exist"]);
    assert_eq!(
        listing(&dir.0),
        ["snap.hdf5"],
        "neither the output nor a temporary file is left"
    );
}

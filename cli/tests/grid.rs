//! `ksph approx --grid` (with `--slice`, `--extent`) and `--image`: a grid evaluation is the
//! evaluation at the grid's cell centres given as explicit targets (x fastest); `.npy`, `.npz`,
//! `.vti` and HDF5 hold the same numbers in the grid's shape, NaN and a status where a target is
//! not ok; the maps draw every not-ok point as "no data" and only those, with a diverging colour
//! scale for signed quantities.

use crate::util::*;
use base64::prelude::{BASE64_STANDARD, Engine as _};
use ksph::scene::{self, Layout};

/// 2-D particles in the unit square with `f = x − 0.4` (signed) and `g = 1 + x y` (positive).
fn particles(dir: &Dir) -> (String, String) {
    let (pts, dx) = scene::layout(Layout::Jittered, 2, 400, 3);
    let rows: Vec<Vec<f64>> = pts
        .iter()
        .map(|p| vec![p[0], p[1], p[0] - 0.4, 1.0 + p[0] * p[1]])
        .collect();
    (
        dir.write("p.csv", csv_text(&["x", "y", "f", "g"], &rows)),
        fmt(1.6 * dx),
    )
}

/// The cell centres of an `nx × ny` grid over `[x0, x1] × [y0, y1]`, x fastest.
/// (Cell size first, then `lo + (i + ½) Δ`, as the grid is documented.)
fn centres(nx: usize, ny: usize, x: (f64, f64), y: (f64, f64)) -> Vec<Vec<f64>> {
    let (dx, dy) = ((x.1 - x.0) / nx as f64, (y.1 - y.0) / ny as f64);
    let mut out = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            out.push(vec![x.0 + (i as f64 + 0.5) * dx, y.0 + (j as f64 + 0.5) * dy]);
        }
    }
    out
}

/// The contents of an SVG's `<text>` elements, trimmed.
fn texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| {
            let body = &t[t.find('>')? + 1..];
            Some(body[..body.find("</text>")?].trim().to_string())
        })
        .collect()
}

fn run_ok(args: &[&str]) -> Run {
    let mut all = vec!["approx"];
    all.extend_from_slice(args);
    let run = ksph(&all);
    assert_eq!(run.code, Some(0), "{all:?}: {}", run.stderr);
    run
}

#[test]
fn a_grid_is_its_cell_centres_as_targets() {
    let dir = Dir::new("grid-targets");
    let (p, h) = particles(&dir);
    let common = [
        "--particles",
        p.as_str(),
        "--order",
        "2",
        "--kernel",
        "wendland-c4",
        "--h",
        &h,
    ];
    // The extent reaches beyond the particles, so that some targets are not ok.
    let grid = run_ok(&[&common[..], &["--grid", "7x5", "--extent", "-0.2:1,0:0.5"]].concat());
    let t = dir.write("t.csv", csv_text(&["x", "y"], &centres(7, 5, (-0.2, 1.0), (0.0, 0.5))));
    let targets = run_ok(&[&common[..], &["--targets", &t]].concat());
    assert_eq!(grid.stdout, targets.stdout);
    let table = Table::parse(&grid.stdout);
    assert_eq!(table.rows.len(), 35);
    assert!((0..35).any(|r| table.status(r) != "ok") && (0..35).any(|r| table.status(r) == "ok"));

    // In 3-D a slice fixes one axis; the grid spans the others.
    let (pts, dx) = scene::layout(Layout::Jittered, 3, 512, 9);
    let rows: Vec<Vec<f64>> = pts.iter().map(|q| vec![q[0], q[1], q[2], q[0] + q[2]]).collect();
    let p3 = dir.write("p3.csv", csv_text(&["x", "y", "z", "f"], &rows));
    let h3 = fmt(1.6 * dx);
    let c3 = [
        "--particles",
        p3.as_str(),
        "--order",
        "1",
        "--kernel",
        "wendland-c2",
        "--h",
        &h3,
    ];
    let sliced = run_ok(
        &[
            &c3[..],
            &["--grid", "4x3", "--slice", "y=0.5", "--extent", "0:1,0.2:0.8"],
        ]
        .concat(),
    );
    let explicit: Vec<Vec<f64>> = centres(4, 3, (0.0, 1.0), (0.2, 0.8))
        .into_iter()
        .map(|c| vec![c[0], 0.5, c[1]])
        .collect();
    let t3 = dir.write("t3.csv", csv_text(&["x", "y", "z"], &explicit));
    assert_eq!(sliced.stdout, run_ok(&[&c3[..], &["--targets", &t3]].concat()).stdout);

    // Bad grids: the flag and what is wrong.
    for (args, needles) in [
        (vec!["--grid", "7"], vec!["--grid 7", "1 count", "2 grid axes"]),
        (vec!["--grid", "7x0"], vec!["--grid 7x0", "\"0\""]),
        (
            vec!["--grid", "7x5", "--slice", "w=1"],
            vec!["--slice w=1", "not an axis"],
        ),
        (
            vec!["--grid", "7x5", "--extent", "0:1"],
            vec!["--extent 0:1", "1 range"],
        ),
        (
            vec!["--grid", "7x5", "--extent", "1:0,0:1"],
            vec!["--extent 1:0,0:1", "empty"],
        ),
        (
            vec!["--grid", "7x5", "--out", "x.vti", "--image", "m.png", "--show", "nope"],
            vec!["--show nope", "f_xy"],
        ),
    ] {
        let mut all = vec!["approx"];
        all.extend_from_slice(&common);
        all.extend_from_slice(&args);
        assert_rejected(&ksph(&all), &needles);
    }
    let mut all = vec!["approx"];
    all.extend_from_slice(&common);
    let vti = dir.path("o.vti");
    all.extend_from_slice(&["--out", &vti]);
    assert_rejected(&ksph(&all), &["o.vti", "--grid"]);
}

/// Without `--extent`, a grid spans the run's box when it has one (`--box`), not the particles'
/// bounding box: particles in [0.1, 0.9]² in the periodic unit square give a grid over [0, 1]².
#[test]
fn a_grid_spans_the_box_of_box() {
    let dir = Dir::new("grid-box");
    let (pts, dx) = scene::layout(Layout::Jittered, 2, 400, 5);
    let rows: Vec<Vec<f64>> = pts
        .iter()
        .map(|p| {
            let (x, y) = (0.1 + 0.8 * p[0], 0.1 + 0.8 * p[1]);
            vec![x, y, 1.0 + x - y]
        })
        .collect();
    let p = dir.write("p.csv", csv_text(&["x", "y", "f"], &rows));
    let h = fmt(2.0 * dx);
    let common = [
        "--particles",
        p.as_str(),
        "--order",
        "1",
        "--kernel",
        "wendland-c2",
        "--h",
        &h,
        "--periodic",
        "--box",
        "0,0:1,1",
    ];
    let grid = run_ok(&[&common[..], &["--grid", "4x5"]].concat());
    let t = dir.write("t.csv", csv_text(&["x", "y"], &centres(4, 5, (0.0, 1.0), (0.0, 1.0))));
    let targets = run_ok(&[&common[..], &["--targets", &t]].concat());
    assert_eq!(grid.stdout, targets.stdout, "the grid is not over the box");
    // `--extent` still decides when given.
    let part = run_ok(&[&common[..], &["--grid", "4x5", "--extent", "0.2:0.6,0.3:0.8"]].concat());
    let t = dir.write("t2.csv", csv_text(&["x", "y"], &centres(4, 5, (0.2, 0.6), (0.3, 0.8))));
    assert_eq!(part.stdout, run_ok(&[&common[..], &["--targets", &t]].concat()).stdout);
}

#[test]
fn grid_arrays_in_npy_npz_and_vti() {
    let dir = Dir::new("grid-arrays");
    let (p, h) = particles(&dir);
    let common = [
        "--particles",
        p.as_str(),
        "--order",
        "2",
        "--kernel",
        "wendland-c4",
        "--h",
        &h,
        "--grid",
        "6x4",
        "--extent",
        "-0.3:1,0:1",
    ];
    let table = Table::parse(&run_ok(&common).stdout);
    let value = |r: usize, name: &str| {
        if table.status(r) == "ok" {
            table.num(r, name)
        } else {
            f64::NAN
        }
    };
    let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());

    // .npy: one quantity, shaped [ny, nx].
    let npy = dir.path("g_x.npy");
    run_ok(&[&common[..], &["--fields", "g", "--derivs", "x", "--out", &npy]].concat());
    let a: ndarray::Array2<f64> = ndarray_npy::read_npy(&npy).unwrap();
    assert_eq!(a.shape(), [4, 6]);
    for (r, v) in a.iter().enumerate() {
        assert!(same(*v, value(r, "g_x")), "row {r}");
    }
    // More than one quantity does not fit a .npy (refused before any work).
    let mut all = vec!["approx"];
    all.extend_from_slice(&common);
    let two = dir.path("two.npy");
    all.extend_from_slice(&["--out", &two]);
    assert_rejected(&ksph(&all), &["two.npy", "one quantity", "f_x"]);

    // A vector operator is a quantity like any: one `.npy` of it, and a map of it (`--show`).
    let vector = ["--vector", "vel=f,g", "--derivs", "curl"];
    let vector_run = Table::parse(&run_ok(&[&common[..], &vector].concat()).stdout);
    let curl = dir.path("curl.npy");
    run_ok(&[&common[..], &vector, &["--out", &curl]].concat());
    let c: ndarray::Array2<f64> = ndarray_npy::read_npy(&curl).unwrap();
    assert_eq!(c.shape(), [4, 6]);
    for (r, v) in c.iter().enumerate() {
        let want = if vector_run.status(r) == "ok" {
            vector_run.num(r, "vel_curl")
        } else {
            f64::NAN
        };
        assert!(same(*v, want), "row {r}");
    }
    let map = dir.path("curl.svg");
    run_ok(
        &[
            &common[..],
            &vector,
            &["--out", &dir.path("c.vti"), "--image", &map, "--show", "vel_curl"],
        ]
        .concat(),
    );
    let svg = std::fs::read_to_string(&map).unwrap();
    assert!(
        texts(&svg).iter().any(|t| t.starts_with("vel_curl from")),
        "{:?}",
        texts(&svg)
    );

    // .npz: every column, the axes' cell centres, the statuses.
    let npz = dir.path("g.npz");
    run_ok(&[&common[..], &["--out", &npz]].concat());
    let mut r = ndarray_npy::NpzReader::new(std::fs::File::open(&npz).unwrap()).unwrap();
    let f_xy: ndarray::Array2<f64> = r.by_name("f_xy").unwrap();
    let status: ndarray::Array2<u8> = r.by_name("status").unwrap();
    let x: ndarray::Array1<f64> = r.by_name("x").unwrap();
    assert_eq!(x.len(), 6);
    assert_eq!(x[0].to_bits(), table.num(0, "x").to_bits());
    for (i, v) in f_xy.iter().enumerate() {
        assert!(same(*v, value(i, "f_xy")));
        assert_eq!(status.as_slice().unwrap()[i] == 0, table.status(i) == "ok");
    }

    // .vti: the image's geometry, the arrays, the valid-point mask.
    let vti = dir.path("g.vti");
    run_ok(&[&common[..], &["--out", &vti]].concat());
    let text = std::fs::read_to_string(&vti).unwrap();
    let doc = roxmltree::Document::parse(&text).unwrap();
    let image = doc.descendants().find(|n| n.has_tag_name("ImageData")).unwrap();
    assert_eq!(image.attribute("WholeExtent"), Some("0 5 0 3 0 0"));
    let origin: Vec<f64> = image
        .attribute("Origin")
        .unwrap()
        .split(' ')
        .map(|v| v.parse().unwrap())
        .collect();
    let spacing: Vec<f64> = image
        .attribute("Spacing")
        .unwrap()
        .split(' ')
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(origin[0], table.num(0, "x"));
    assert_eq!(origin[1], table.num(0, "y"));
    assert!((spacing[0] - 1.3 / 6.0).abs() < 1e-15 && (spacing[1] - 0.25).abs() < 1e-15);
    let array = |name: &str| {
        let node = doc
            .descendants()
            .find(|n| n.has_tag_name("DataArray") && n.attribute("Name") == Some(name))
            .unwrap_or_else(|| panic!("no array {name}"));
        let bytes = BASE64_STANDARD.decode(node.text().unwrap().trim()).unwrap();
        let count = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
        assert_eq!(count, bytes.len() - 8);
        (node.attribute("type").unwrap().to_string(), bytes[8..].to_vec())
    };
    let (kind, bytes) = array("g_yy");
    assert_eq!(kind, "Float64");
    for (i, c) in bytes.chunks_exact(8).enumerate() {
        assert!(
            same(f64::from_le_bytes(c.try_into().unwrap()), value(i, "g_yy")),
            "point {i}"
        );
    }
    let (_, mask) = array("vtkValidPointMask");
    assert_eq!(mask.len(), 24);
    for (i, &m) in mask.iter().enumerate() {
        assert_eq!(m == 1, table.status(i) == "ok", "point {i}");
    }
}

#[cfg(feature = "hdf5")]
#[test]
fn grid_in_hdf5_has_the_grid_shape() {
    let dir = Dir::new("grid-h5");
    let (p, h) = particles(&dir);
    let out = dir.path("g.h5");
    let table = Table::parse(
        &run_ok(&[
            "--particles",
            &p,
            "--order",
            "1",
            "--kernel",
            "wendland-c2",
            "--h",
            &h,
            "--grid",
            "5x3",
        ])
        .stdout,
    );
    run_ok(&[
        "--particles",
        &p,
        "--order",
        "1",
        "--kernel",
        "wendland-c2",
        "--h",
        &h,
        "--grid",
        "5x3",
        "--out",
        &out,
    ]);
    let f = h5::open(&out);
    let d = f.dataset("Grid/f_x").unwrap();
    assert_eq!(d.shape(), vec![3, 5]);
    let v = d.read_raw::<f64>().unwrap();
    for (i, x) in v.iter().enumerate() {
        if table.status(i) == "ok" {
            assert_eq!(*x, table.num(i, "f_x"));
        }
    }
    assert_eq!(f.dataset("Grid/x").unwrap().read_raw::<f64>().unwrap().len(), 5);
}

/// The PNG embedded in an SVG map: its size and RGB pixels.
fn embedded_raster(svg: &str) -> (u32, u32, Vec<u8>) {
    let start = svg.find("data:image/png;base64,").expect("an embedded PNG") + "data:image/png;base64,".len();
    let end = start + svg[start..].find('"').unwrap();
    let bytes = BASE64_STANDARD.decode(&svg[start..end]).unwrap();
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

#[test]
fn maps_show_no_data_exactly_where_targets_fail() {
    let dir = Dir::new("grid-image");
    let (p, h) = particles(&dir);
    let (nx, ny) = (20usize, 16usize);
    let grid = format!("{nx}x{ny}");
    let common = [
        "--particles",
        p.as_str(),
        "--order",
        "2",
        "--kernel",
        "wendland-c4",
        "--h",
        &h,
        "--grid",
        &grid,
        "--extent",
        "-0.4:1,0:1",
    ];
    let table = Table::parse(&run_ok(&common).stdout);
    let grey = |c: &[u8]| (c == [200, 200, 200]) || (c == [150, 150, 150]);
    for (field, signed) in [("f", true), ("g", false)] {
        let svg_path = dir.path(&format!("{field}.svg"));
        run_ok(
            &[
                &common[..],
                &["--out", &dir.path("o.csv"), "--image", &svg_path, "--show", field],
            ]
            .concat(),
        );
        let svg = std::fs::read_to_string(&svg_path).unwrap();
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        let labels = texts(&svg);
        for needle in ["no data", "x", "y", field] {
            assert!(
                labels.iter().any(|l| l == needle),
                "{needle:?} missing from the SVG's text {labels:?}"
            );
        }
        assert!(
            labels.iter().any(|l| l.starts_with(&format!("{field} from "))),
            "title: {labels:?}"
        );
        let (w, hgt, px) = embedded_raster(&svg);
        let mut no_data = 0;
        for py in 0..hgt as usize {
            // The raster's rows go down, the grid's y up; nearest grid point per pixel.
            let iy = ny - 1 - (py * ny / hgt as usize).min(ny - 1);
            for pxl in 0..w as usize {
                let ix = (pxl * nx / w as usize).min(nx - 1);
                let c = &px[3 * (py * w as usize + pxl)..3 * (py * w as usize + pxl) + 3];
                let t = iy * nx + ix;
                let ok = table.status(t) == "ok";
                assert_eq!(
                    !grey(c),
                    ok,
                    "pixel ({pxl}, {py}) of grid point {t} ({}) has {c:?}",
                    table.status(t)
                );
                no_data += usize::from(!ok);
                if ok && signed {
                    // Diverging: blue where f < 0, red where f > 0, white-ish near 0.
                    let f = table.num(t, "f");
                    let (r, b) = (c[0] as i32, c[2] as i32);
                    if f < -0.1 {
                        assert!(b > r, "f = {f}: {c:?} is not blue");
                    } else if f > 0.1 {
                        assert!(r > b, "f = {f}: {c:?} is not red");
                    }
                }
            }
        }
        assert!(no_data > 0, "the extent reaches beyond the particles");
        if !signed {
            // Sequential (viridis): no white anywhere in the map.
            assert!(px.chunks_exact(3).all(|c| !(c[0] > 240 && c[1] > 240 && c[2] > 240)));
        }
    }
    // PNG: a picture of the layout's size, drawn with text (many grey levels of antialiasing).
    let png_path = dir.path("f.png");
    run_ok(&[&common[..], &["--image", &png_path, "--show", "f"]].concat());
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png_path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    // The same layout as the SVG of the same map.
    let svg = std::fs::read_to_string(dir.path("f.svg")).unwrap();
    let size = |name: &str| -> u32 {
        let at = svg.find(&format!(" {name}=\"")).unwrap() + name.len() + 3;
        svg[at..at + svg[at..].find('"').unwrap()].parse().unwrap()
    };
    assert_eq!((info.width, info.height), (size("width"), size("height")));
    let greys: std::collections::HashSet<u8> = buf
        .chunks_exact(3)
        .filter(|c| c[0] == c[1] && c[1] == c[2])
        .map(|c| c[0])
        .collect();
    assert!(greys.len() > 20, "text is drawn ({} grey levels)", greys.len());
    // A map needs two grid axes.
    let mut all = vec!["approx"];
    all.extend_from_slice(&["--particles", &p, "--order", "1", "--kernel", "wendland-c2", "--h", &h]);
    all.extend_from_slice(&["--grid", "8", "--slice", "y=0.5", "--image", &png_path]);
    assert_rejected(&ksph(&all), &["--image", "two axes"]);
}

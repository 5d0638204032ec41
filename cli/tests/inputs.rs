//! The input flags that hold for every format, on CSV files: `--fields` keeps and orders the
//! columns it names (an unknown one is refused with the fields there are), `--type` belongs to
//! HDF5 snapshots only.

use crate::util::*;

#[test]
fn fields_select_and_order_csv_columns() {
    let dir = Dir::new("csv-fields");
    let rows: Vec<Vec<f64>> = (0..30)
        .map(|i| {
            let (x, y) = ((i % 6) as f64 / 5.0, (i / 6) as f64 / 4.0);
            vec![x, y, 1.0 + x, 2.0 * y, x * y]
        })
        .collect();
    let p = dir.write("p.csv", csv_text(&["x", "y", "a", "b", "c"], &rows));
    let base = [
        "--particles",
        p.as_str(),
        "--order",
        "1",
        "--kernel",
        "wendland-c2",
        "--h",
        "0.5",
    ];
    let (all, _) = approx_ok(&base);
    let (some, _) = approx_ok(&[&base[..], &["--fields", "c,a"]].concat());
    let names: Vec<&str> = some.header.iter().map(String::as_str).collect();
    assert_eq!(
        names,
        [
            "x", "y", "c", "c_x", "c_y", "a", "a_x", "a_y", "rcond", "lambda", "status"
        ]
    );
    for r in 0..rows.len() {
        for col in ["c", "c_y", "a_x"] {
            assert_eq!(some.cell(r, col), all.cell(r, col), "row {r} {col}");
        }
    }
    let run = ksph(&[&["approx"][..], &base, &["--fields", "a,d"]].concat());
    assert_rejected(&run, &["--fields", "p.csv", "\"d\"", "\"b\""]);
    let run = ksph(&[&["approx"][..], &base, &["--type", "PartType0"]].concat());
    assert_rejected(&run, &["--type PartType0", "p.csv", "not an HDF5 snapshot"]);
}

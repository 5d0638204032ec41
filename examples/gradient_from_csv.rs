//! A field sampled on particles in a CSV file, to its gradient at the particles.
//!
//! `cargo run --release -p ksph --example gradient_from_csv -- P.csv FIELD [H]`
//!
//! P.csv has a header with `x,y` (2-D), an optional `vol` column (volumes, default 1) and the
//! field's column; `H` is the smoothing length (default 1.3 times the mean spacing). Without
//! arguments the example writes a small file of its own first (f = sin x · cos y on a jittered
//! lattice) and reads it back. The output is CSV on stdout: `x,y,f_x,f_y,status`, with empty
//! cells where a target is not `ok`. (The `ksph approx` command does the same with every option;
//! this is the library call behind it.)

use ksph::{Approximator, KernelKind, ParticleSet, Quantity, Request, Smoothing};
use std::error::Error;

/// A CSV file read by columns: the header's names and one vector per column.
struct Columns {
    header: Vec<String>,
    columns: Vec<Vec<f64>>,
}

/// The columns of a CSV file with a header: every cell a number, or an error naming the line.
fn read_csv(path: &str) -> Result<Columns, Box<dyn Error>> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .ok_or(format!("{path}: empty file"))?
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let mut columns = vec![Vec::new(); header.len()];
    for (i, line) in lines.enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != header.len() {
            return Err(format!(
                "{path}, line {}: {} cells, expected {}",
                i + 2,
                cells.len(),
                header.len()
            )
            .into());
        }
        for (c, cell) in cells.iter().enumerate() {
            let v: f64 = cell
                .trim()
                .parse()
                .map_err(|_| format!("{path}, line {}, column {}: {cell:?} is not a number", i + 2, header[c]))?;
            columns[c].push(v);
        }
    }
    Ok(Columns { header, columns })
}

/// A jittered 30 × 30 lattice on [0, 1]² with f = sin x · cos y, written to a temporary file.
fn sample_file() -> std::io::Result<String> {
    let n = 30;
    let dx = 1.0 / n as f64;
    let mut text = String::from("x,y,vol,f\n");
    let mut seed = 1u64;
    let mut jitter = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.4 * dx
    };
    for i in 0..n * n {
        let x = ((i % n) as f64 + 0.5) * dx + jitter();
        let y = ((i / n) as f64 + 0.5) * dx + jitter();
        text += &format!("{x:?},{y:?},{:?},{:?}\n", dx * dx, x.sin() * y.cos());
    }
    let path = std::env::temp_dir().join(format!("ksph-gradient-example-{}.csv", std::process::id()));
    std::fs::write(&path, text)?;
    Ok(path.to_string_lossy().into_owned())
}

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let own_file = args.is_empty();
    let (path, field) = match args.as_slice() {
        [] => (sample_file()?, "f".to_string()),
        [path, field, ..] => (path.clone(), field.clone()),
        _ => return Err("usage: gradient_from_csv P.csv FIELD [H]".into()),
    };
    let Columns { header, columns } = read_csv(&path)?;
    let col = |name: &str| header.iter().position(|h| h == name);
    let (Some(x), Some(y)) = (col("x"), col("y")) else {
        return Err(format!("{path}: the header needs columns x and y").into());
    };
    let f = col(&field).ok_or(format!("{path}: no column {field:?} (columns: {})", header.join(", ")))?;
    let n = columns[x].len();
    let coords: Vec<f64> = (0..n).flat_map(|i| [columns[x][i], columns[y][i]]).collect();
    let volumes = col("vol").map_or(vec![1.0; n], |v| columns[v].clone());
    let particles = ParticleSet::new(2, &coords)?.with_volumes(volumes)?;

    // The mean spacing of n particles in their bounding box, unless H was given.
    let extent = |c: usize| {
        columns[c].iter().fold(f64::NEG_INFINITY, |a, &v| a.max(v))
            - columns[c].iter().fold(f64::INFINITY, |a, &v| a.min(v))
    };
    let h = match args.get(2) {
        Some(h) => h.parse().map_err(|_| format!("H = {h:?} is not a number"))?,
        None => 1.3 * (extent(x) * extent(y) / n as f64).sqrt(),
    };

    // The gradient alone: order 1 (the least that has it), only its rows kept.
    let request = Request::new(vec![Quantity::Gradient])?;
    let config = request.config(KernelKind::WendlandC4, None, Smoothing::Fixed(h), 2)?;
    let eval = Approximator::new(&particles, config)?.evaluate_at_particles(&[&columns[f]])?;

    println!("x,y,{field}_x,{field}_y,status");
    for (i, (px, py)) in columns[x].iter().zip(&columns[y]).enumerate() {
        let cells = match eval.row(i, 0) {
            Some(g) => format!("{:?},{:?}", g[0], g[1]),
            None => ",".to_string(),
        };
        println!("{px:?},{py:?},{cells},{}", eval.status(i));
    }
    let counts: Vec<String> = eval
        .status_counts()
        .iter()
        .filter(|(_, c)| *c > 0)
        .map(|(s, c)| format!("{c} {s}"))
        .collect();
    eprintln!("{path}: {n} particles, h = {h:.3e}: {}", counts.join(", "));
    if own_file {
        std::fs::remove_file(&path)?;
    }
    Ok(())
}

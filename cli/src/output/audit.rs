//! The audit's pictures of its targets: the `--vtu` unstructured grid (one vertex per target
//! with its status, rcond, Λ̂, moment defects) and the `--map` figure, and the amplification
//! indicator they and the reports show.

use super::plot::{self, MapPanel};
use super::results::status_code;
use super::safe_file::OutputFile;
use super::vtu::VtkArray;
use crate::failure::Failure;
use ksph::audit::{self, Audit, Spread};
use std::io::Write;

/// The amplification indicator `Λ̂` of every target (docs/method.md §10) and the threshold above
/// which a target is unstable_stencil.
pub struct Amplification {
    /// `None` where no weights were formed (too few neighbours, a singular or ill-conditioned
    /// system).
    pub values: Vec<Option<f64>>,
    pub threshold: f64,
}

/// Min, median, 99th percentile (nearest rank) and max.
#[derive(Clone, Copy, Debug)]
pub struct Quantiles {
    pub spread: Spread,
    pub p99: f64,
}

impl Amplification {
    /// The value of target `t`, if finite.
    pub fn at(&self, t: usize) -> Option<f64> {
        self.values[t].filter(|v| v.is_finite())
    }

    pub fn finite(&self) -> Vec<f64> {
        (0..self.values.len()).filter_map(|t| self.at(t)).collect()
    }

    /// Over the targets that have a value; `None` when none has.
    pub fn quantiles(&self) -> Option<Quantiles> {
        let mut v = self.finite();
        let spread = Spread::of(v.iter().copied())?;
        v.sort_by(f64::total_cmp);
        // Nearest rank: the smallest value with at least 99 % of the values at or below it.
        let rank = (99 * v.len()).div_ceil(100).max(1);
        Some(Quantiles {
            spread,
            p99: v[rank - 1],
        })
    }

    /// The `n` targets with the largest `Λ̂`, largest first (ties in target order).
    pub fn largest(&self, n: usize) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.values.len()).filter(|&t| self.at(t).is_some()).collect();
        order.sort_by(|&a, &b| {
            let (x, y) = (self.at(a).unwrap_or(0.0), self.at(b).unwrap_or(0.0));
            y.total_cmp(&x).then(a.cmp(&b))
        });
        order.truncate(n);
        order
    }
}

fn vtu_xml<W: Write>(a: &Audit, lambda: &Amplification, out: W) -> std::io::Result<W> {
    use quick_xml::events::{BytesDecl, Event};
    let t = &a.targets;
    let n = t.len();
    let point_data = [
        VtkArray::i32s("status", t.iter().map(|r| i32::from(status_code(r.status)))),
        VtkArray::f64s(Some("rcond"), 1, t.iter().map(|r| r.rcond)),
        VtkArray::f64s(Some("lambda"), 1, (0..n).map(|i| lambda.at(i).unwrap_or(0.0))),
        VtkArray::i32s("neighbours", t.iter().map(|r| r.neighbours as i32)),
        VtkArray::f64s(Some("scale"), 1, t.iter().map(|r| r.scale)),
        VtkArray::f64s(Some("max_scaled_error"), 1, t.iter().map(|r| r.max_scaled_error)),
        VtkArray::f64s(Some("observed_constant"), 1, t.iter().map(|r| r.observed_constant())),
        VtkArray::i32s("failed", t.iter().map(|r| i32::from(r.failed()))),
        VtkArray::f64s(Some("moment0_defect"), 1, t.iter().map(|r| r.moments.zeroth_defect())),
        VtkArray::f64s(Some("moment1_defect"), 1, t.iter().map(|r| r.moments.first_defect())),
        VtkArray::f64s(
            Some("moment2_defect"),
            1,
            t.iter().map(|r| r.moments.second_defect(a.mu2, a.dim)),
        ),
    ];
    let points = VtkArray::f64s(None, 3, t.iter().flat_map(|r| r.position));
    /// VTK's cell type of a single point.
    const VTK_VERTEX: u8 = 1;
    let cells = [
        VtkArray::u64s("connectivity", 0..n as u64),
        VtkArray::u64s("offsets", 1..=n as u64),
        VtkArray::u8s("types", vec![VTK_VERTEX; n]),
    ];
    let count = n.to_string();
    let mut xml = quick_xml::Writer::new_with_indent(out, b' ', 2);
    xml.write_event(Event::Decl(BytesDecl::new("1.0", None, None)))?;
    xml.create_element("VTKFile")
        .with_attributes([
            ("type", "UnstructuredGrid"),
            ("version", "1.0"),
            ("byte_order", "LittleEndian"),
            ("header_type", "UInt64"),
        ])
        .write_inner_content(|xml| {
            xml.create_element("UnstructuredGrid").write_inner_content(|xml| {
                xml.create_element("Piece")
                    .with_attributes([("NumberOfPoints", count.as_str()), ("NumberOfCells", count.as_str())])
                    .write_inner_content(|xml| {
                        xml.create_element("PointData")
                            .with_attribute(("Scalars", "status"))
                            .write_inner_content(|xml| point_data.iter().try_for_each(|d| d.write(xml)))?;
                        xml.create_element("Points")
                            .write_inner_content(|xml| points.write(xml))?;
                        xml.create_element("Cells")
                            .write_inner_content(|xml| cells.iter().try_for_each(|d| d.write(xml)))?;
                        Ok(())
                    })?;
                Ok(())
            })?;
            Ok(())
        })?;
    let mut out = xml.into_inner();
    out.write_all(b"\n")?;
    Ok(out)
}

pub fn write_vtu(a: &Audit, lambda: &Amplification, mut out: OutputFile) -> Result<(), Failure> {
    vtu_xml(a, lambda, std::io::BufWriter::new(&mut out))
        .and_then(|mut w| w.flush())
        .map_err(|e| out.cannot(&e))?;
    out.commit()
}

pub fn map_svg(a: &Audit, lambda: &Amplification, source: &str) -> Result<String, String> {
    let panel = |title: &str, value: &dyn Fn(usize, &audit::TargetReport) -> Option<f64>| MapPanel {
        title: title.into(),
        points: a
            .targets
            .iter()
            .enumerate()
            .map(|(t, r)| (r.position[0], r.position[1], value(t, r)))
            .collect(),
    };
    let panels = [
        panel("|Σ K ΔΩ − 1|", &|_, r| Some(r.moments.zeroth_defect())),
        panel("|Σ (x_j − x) K ΔΩ| / h", &|_, r| Some(r.moments.first_defect())),
        panel("max |m₂ − μ₂ I| / μ₂", &|_, r| {
            Some(r.moments.second_defect(a.mu2, a.dim))
        }),
        panel("rcond = 1/κ₁(Â)", &|_, r| (r.rcond > 0.0).then_some(r.rcond)),
        panel("Λ̂ = max_α H^|α| Σ_j |φ_αj|", &|t, _| lambda.at(t)),
    ];
    plot::map_figure(
        &format!("ksph audit: {source}, {} kernel, order {}", a.kernel, a.order),
        &panels,
        "colour: log10 of the value per target; grey: no system (rcond) or no weights (Λ̂) formed",
    )
}

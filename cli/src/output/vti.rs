//! VTK XML image data (`.vti`) of a grid evaluation: one point per grid point (VTK's `ImageData`
//! has three axes; a sliced axis, or one the particles lack, has one point at the slice's value,
//! or 0), every output column as a `Float64` point array (NaN where the target is not ok), `rcond`,
//! `status` (codes, see `status_legend`), and `vtkValidPointMask` (1 where ok), the array
//! ParaView's own probes use to mark points without data. A comment after the XML declaration
//! says how the file was made.

use super::results::{Results, status_code};
use crate::input::grid::Grid;
use crate::output::vtu::VtkArray;
use quick_xml::events::{BytesDecl, BytesText, Event};
use std::io::Write;

pub fn write<W: Write>(out: W, r: &Results, grid: &Grid) -> std::io::Result<()> {
    let mut extent = [0usize; 3];
    let mut origin = [0.0f64; 3];
    let mut spacing = [1.0f64; 3];
    for (g, &a) in grid.axes.iter().enumerate() {
        extent[a] = grid.counts[g] - 1;
        origin[a] = grid.lower[g] + 0.5 * grid.spacing(g);
        spacing[a] = grid.spacing(g);
    }
    for &(a, v) in &grid.slices {
        origin[a] = v;
    }
    let join = |v: &[String]| v.join(" ");
    let whole = join(
        &extent
            .iter()
            .flat_map(|&e| ["0".to_string(), e.to_string()])
            .collect::<Vec<_>>(),
    );
    let origin = join(&origin.iter().map(|v| v.to_string()).collect::<Vec<_>>());
    let spacing = join(&spacing.iter().map(|v| v.to_string()).collect::<Vec<_>>());
    let n = r.evaluation.len();

    let mut arrays: Vec<VtkArray> = r.data().map(|c| VtkArray::f64s(Some(&c.name), 1, c.values)).collect();
    arrays.push(VtkArray::f64s(
        Some("rcond"),
        1,
        (0..n).map(|t| r.evaluation.rcond(t).unwrap_or(f64::NAN)),
    ));
    arrays.push(VtkArray::u8s(
        "status",
        (0..n).map(|t| status_code(r.evaluation.status(t))).collect(),
    ));
    arrays.push(VtkArray::u8s(
        "vtkValidPointMask",
        (0..n).map(|t| u8::from(r.evaluation.status(t).is_ok())).collect(),
    ));
    let first = r.columns.first().zip(r.field_names.first()).map(|(c, f)| c.name(f));
    // What produced the file, as a comment (VTK readers skip comments).
    let about: Vec<String> = r.info.pairs.iter().map(|(k, v)| format!("{k}: {v}")).collect();
    let about = format!(" ksph approx; {} ", about.join("; ").replace("--", "- -"));

    let mut xml = quick_xml::Writer::new_with_indent(out, b' ', 2);
    xml.write_event(Event::Decl(BytesDecl::new("1.0", None, None)))?;
    xml.write_event(Event::Comment(BytesText::from_escaped(about.as_str())))?;
    xml.create_element("VTKFile")
        .with_attributes([
            ("type", "ImageData"),
            ("version", "1.0"),
            ("byte_order", "LittleEndian"),
            ("header_type", "UInt64"),
        ])
        .write_inner_content(|xml| {
            xml.create_element("ImageData")
                .with_attributes([
                    ("WholeExtent", whole.as_str()),
                    ("Origin", origin.as_str()),
                    ("Spacing", spacing.as_str()),
                ])
                .write_inner_content(|xml| {
                    xml.create_element("Piece")
                        .with_attribute(("Extent", whole.as_str()))
                        .write_inner_content(|xml| {
                            let mut point_data = xml.create_element("PointData");
                            if let Some(name) = &first {
                                point_data = point_data.with_attribute(("Scalars", name.as_str()));
                            }
                            point_data.write_inner_content(|xml| arrays.iter().try_for_each(|d| d.write(xml)))?;
                            xml.create_element("CellData").write_empty()?;
                            Ok(())
                        })?;
                    Ok(())
                })?;
            Ok(())
        })?;
    let mut out = xml.into_inner();
    out.write_all(b"\n")?;
    out.flush()
}

//! VTK XML data arrays (`<DataArray format="binary">`, base64 of a UInt64 byte count and the
//! little-endian values), shared by `audit --vtu` (unstructured grid of targets) and the `.vti`
//! image data of `approx --grid`.

use base64::prelude::{BASE64_STANDARD, Engine as _};
use std::io::Write;

/// One `DataArray` of a VTK XML file: its type name, its name (none for the points), its
/// components and its values as little-endian bytes.
pub struct VtkArray {
    kind: &'static str,
    name: Option<String>,
    components: usize,
    bytes: Vec<u8>,
}

impl VtkArray {
    pub fn f64s(name: Option<&str>, components: usize, values: impl IntoIterator<Item = f64>) -> VtkArray {
        VtkArray {
            kind: "Float64",
            name: name.map(str::to_string),
            components,
            bytes: values.into_iter().flat_map(f64::to_le_bytes).collect(),
        }
    }

    pub fn i32s(name: &str, values: impl IntoIterator<Item = i32>) -> VtkArray {
        VtkArray {
            kind: "Int32",
            name: Some(name.to_string()),
            components: 1,
            bytes: values.into_iter().flat_map(i32::to_le_bytes).collect(),
        }
    }

    pub fn u64s(name: &str, values: impl IntoIterator<Item = u64>) -> VtkArray {
        VtkArray {
            kind: "UInt64",
            name: Some(name.to_string()),
            components: 1,
            bytes: values.into_iter().flat_map(u64::to_le_bytes).collect(),
        }
    }

    pub fn u8s(name: &str, values: Vec<u8>) -> VtkArray {
        VtkArray {
            kind: "UInt8",
            name: Some(name.to_string()),
            components: 1,
            bytes: values,
        }
    }

    /// `<DataArray … format="binary">`: inline binary data, base64 of the byte count (a UInt64,
    /// the file's `header_type`) followed by the bytes.
    pub fn write<W: Write>(&self, xml: &mut quick_xml::Writer<W>) -> std::io::Result<()> {
        let components = self.components.to_string();
        let mut attributes = vec![("type", self.kind)];
        if let Some(name) = &self.name {
            attributes.push(("Name", name.as_str()));
        }
        attributes.extend([("format", "binary"), ("NumberOfComponents", components.as_str())]);
        let mut data = (self.bytes.len() as u64).to_le_bytes().to_vec();
        data.extend_from_slice(&self.bytes);
        xml.create_element("DataArray")
            .with_attributes(attributes)
            .write_text_content(quick_xml::events::BytesText::new(&BASE64_STANDARD.encode(&data)))?;
        Ok(())
    }
}

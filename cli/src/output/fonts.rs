//! The font every figure's text is measured and drawn with: DejaVu Sans (Bitstream Vera licence,
//! free to embed), compiled into the binary by the `dejavu` crate and registered with plotters'
//! ab_glyph text layout, so that PNG maps render labels on a machine without system fonts and
//! the SVG figures' layout uses real glyph widths. Registered once per process.

use std::sync::Once;

/// The family name the figures ask for.
pub const FAMILY: &str = "sans-serif";

/// Registers DejaVu Sans as [`FAMILY`] (normal and bold). Idempotent.
pub fn register() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        use plotters::style::FontStyle;
        // The embedded files are valid TrueType fonts; a failure would leave the figures without
        // text, which the figure tests would catch, not a user.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, dejavu::sans::regular());
        let _ = plotters::style::register_font(FAMILY, FontStyle::Bold, dejavu::sans::bold());
    });
}

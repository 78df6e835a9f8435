//! The one font of every picture the project draws with `plotters` (heat maps, the rendered
//! run's legend): DejaVu Sans Mono, compiled in and rasterised by `ab_glyph`, so no system
//! font library is needed (Bitstream Vera licence: `assets/DejaVuSansMono.LICENSE`).

use std::sync::Once;

use plotters::style::FontStyle;

static FONT: &[u8] = include_bytes!("../assets/DejaVuSansMono.ttf");

/// The family name to use in plotters text styles.
pub const FAMILY: &str = "sans-serif";

/// Register the font with plotters as [`FAMILY`] (idempotent; call before drawing text).
pub fn register() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The bytes are a compiled-in asset; a broken asset shows as missing text, which the
        // heat-map and render tests catch.
        let _ = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

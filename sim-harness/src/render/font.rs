//! The typeface of every picture: DejaVu Sans, cut to Latin-1 and a few symbols (32 KB), shipped
//! in `assets/fonts/` (licence and how it was cut: `assets/fonts/LICENSE-DejaVu.txt`) and
//! compiled into the binary. Text then looks the same on every machine and needs no system
//! font library (plotters' own font loading goes through fontconfig and FreeType).

use std::sync::OnceLock;

use plotters::style::{FontDesc, FontFamily, FontStyle, RGBColor, TextStyle};

use super::DrawError;

/// The name the font is registered under with plotters.
const FAMILY: &str = "marc-sans";

/// The font file.
static TTF: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans-subset.ttf");

/// Registers the font with plotters once per process; every drawing function calls it first.
pub(crate) fn register() -> Result<(), DrawError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok =
        *REGISTERED.get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, TTF).is_ok());
    if ok { Ok(()) } else { Err(DrawError::new("the shipped font does not parse".into())) }
}

/// Text `size_px` high (the font's em box, px) in `color`.
pub(crate) fn style(size_px: f64, color: RGBColor) -> TextStyle<'static> {
    FontDesc::new(FontFamily::Name(FAMILY), size_px, FontStyle::Normal).color(&color)
}

//! The font for the plots' text.
//!
//! plotters lays out text (for SVG as well as PNG) and rasterises it (PNG) with ab_glyph,
//! from a TrueType file registered once per process. No font ships with the crate: it is
//! read at run time from `PNEUMARM_REPORT_FONT` if set, else from the usual places of DejaVu
//! Sans or Liberation Sans. On Debian and Ubuntu, `apt-get install fonts-dejavu-core`
//! provides it.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::style::FontStyle;

use crate::ReportError;

/// The environment variable naming a TrueType/OpenType font file to use.
pub const FONT_ENV: &str = "PNEUMARM_REPORT_FONT";

/// Where distributions put a plain sans-serif font (Debian/Ubuntu, Fedora, Arch, macOS).
pub const FONT_CANDIDATES: &[&str] = &[
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu-sans-fonts/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/liberation-sans/LiberationSans-Regular.ttf",
    "/Library/Fonts/Arial.ttf",
    "/System/Library/Fonts/Supplemental/Arial.ttf",
];

/// The family name the plots ask for.
pub const FAMILY: &str = "sans-serif";

static REGISTERED: OnceLock<Result<PathBuf, String>> = OnceLock::new();

/// The font file that would be used: `PNEUMARM_REPORT_FONT`, else the first candidate that
/// exists.
pub fn find_font() -> Result<PathBuf, ReportError> {
    if let Some(p) = std::env::var_os(FONT_ENV) {
        let p = PathBuf::from(p);
        if p.is_file() {
            return Ok(p);
        }
        return Err(ReportError::Font(format!(
            "{FONT_ENV}={} is not a file",
            p.display()
        )));
    }
    FONT_CANDIDATES
        .iter()
        .map(Path::new)
        .find(|p| p.is_file())
        .map(Path::to_path_buf)
        .ok_or_else(|| {
            ReportError::Font(format!(
                "no font for the plots' text: install one (Debian/Ubuntu: apt-get install \
                 fonts-dejavu-core) or set {FONT_ENV} to a .ttf file; looked for {}",
                FONT_CANDIDATES.join(", ")
            ))
        })
}

/// Registers the font with plotters once per process; later calls return the first result.
pub fn ensure_font() -> Result<PathBuf, ReportError> {
    REGISTERED
        .get_or_init(|| {
            let path = find_font().map_err(|e| e.to_string())?;
            let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
            // plotters keeps the font for the life of the process.
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            plotters::style::register_font(FAMILY, FontStyle::Normal, bytes)
                .map_err(|_| format!("{}: not a usable TrueType/OpenType font", path.display()))?;
            Ok(path)
        })
        .clone()
        .map_err(ReportError::Font)
}

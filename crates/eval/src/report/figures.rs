//! Line charts for the report (Figures 1–2 and success vs noise), as SVG and PNG via plotters.
//!
//! Text is laid out with a TrueType font: the file named by `TVBID_FONT`, else the first of
//! [`FONT_CANDIDATES`] that exists (DejaVu Sans ships with most Linux images). Without one, rendering
//! fails with an error that says how to point `TVBID_FONT` at a `.ttf` file.

use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use crate::error::{EvalError, Result};

/// Fonts tried, in order, for PNG output.
pub const FONT_CANDIDATES: [&str; 3] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
];

/// Registers a font for bitmap text once; returns whether one is available.
fn font_available() -> bool {
    static FONT: OnceLock<bool> = OnceLock::new();
    *FONT.get_or_init(|| {
        let env = std::env::var("TVBID_FONT").ok();
        let candidates = env.iter().map(String::as_str).chain(FONT_CANDIDATES);
        for path in candidates {
            if let Ok(bytes) = std::fs::read(path) {
                // plotters keeps fonts for the life of the process.
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        false
    })
}

/// A named series of (x, y) points.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Points, in x order.
    pub points: Vec<(f64, f64)>,
    /// An interval band `(low, high)` per point (e.g. a 95 % CI), drawn shaded; empty for none.
    pub band: Vec<(f64, f64)>,
}

/// A line chart with markers, one colour per series.
#[derive(Clone, Debug)]
pub struct LineChart {
    /// Title above the plot.
    pub title: String,
    /// X-axis label.
    pub x_label: String,
    /// Y-axis label.
    pub y_label: String,
    /// The series.
    pub series: Vec<Series>,
}

/// What [`LineChart::render`] wrote.
#[derive(Clone, Debug)]
pub struct Rendered {
    /// The SVG file.
    pub svg: PathBuf,
    /// The PNG file.
    pub png: PathBuf,
}

impl LineChart {
    /// Writes `<stem>.svg` and `<stem>.png` (both 720 × 480).
    pub fn render(&self, stem: &Path) -> Result<Rendered> {
        let svg = stem.with_extension("svg");
        if !font_available() {
            return Err(EvalError::Plot {
                path: svg,
                msg: "no TrueType font found for chart text; set TVBID_FONT to a .ttf file".into(),
            });
        }
        // Both files are drawn in memory and written atomically: an interrupted report never
        // leaves a partial figure at its path.
        let mut text = String::new();
        {
            let root = SVGBackend::with_string(&mut text, (720, 480)).into_drawing_area();
            self.draw(root).map_err(|msg| EvalError::Plot {
                path: svg.clone(),
                msg,
            })?;
        }
        vqbet::files::write_atomic(&svg, text.as_bytes()).map_err(|e| EvalError::io(&svg, e))?;
        let png = {
            let path = stem.with_extension("png");
            let (w, h) = (720u32, 480u32);
            let mut buf = vec![0u8; (w * h * 3) as usize];
            {
                let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
                self.draw(root).map_err(|msg| EvalError::Plot {
                    path: path.clone(),
                    msg,
                })?;
            }
            let mut bytes = std::io::Cursor::new(Vec::new());
            image::write_buffer_with_format(
                &mut bytes,
                &buf,
                w,
                h,
                image::ExtendedColorType::Rgb8,
                image::ImageFormat::Png,
            )
            .map_err(|e| EvalError::Plot {
                path: path.clone(),
                msg: e.to_string(),
            })?;
            vqbet::files::write_atomic(&path, bytes.get_ref())
                .map_err(|e| EvalError::io(&path, e))?;
            path
        };
        Ok(Rendered { svg, png })
    }

    /// The legend goes where the lines are not: upper right when they mostly fall, upper left otherwise.
    fn legend_position(&self) -> SeriesLabelPosition {
        let falling = self
            .series
            .iter()
            .filter(|s| s.points.len() >= 2)
            .filter(|s| s.points[s.points.len() - 1].1 < s.points[0].1)
            .count();
        if 2 * falling > self.series.len() {
            SeriesLabelPosition::UpperRight
        } else {
            SeriesLabelPosition::UpperLeft
        }
    }

    fn draw<DB: DrawingBackend>(
        &self,
        root: DrawingArea<DB, plotters::coord::Shift>,
    ) -> std::result::Result<(), String> {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(err)?;
        let band_pts = self.series.iter().flat_map(|s| {
            s.points
                .iter()
                .zip(&s.band)
                .flat_map(|(&(x, _), &(lo, hi))| [(x, lo), (x, hi)])
        });
        let pts: Vec<(f64, f64)> = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .chain(band_pts)
            .collect();
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(x, y) in pts.iter().filter(|(x, y)| x.is_finite() && y.is_finite()) {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if x0 > x1 {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        let pad_x = ((x1 - x0) * 0.05).max(1e-3);
        let pad_y = ((y1 - y0) * 0.1).max(1e-3);
        let mut chart = ChartBuilder::on(&root)
            .caption(&self.title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .build_cartesian_2d((x0 - pad_x)..(x1 + pad_x), (y0 - pad_y)..(y1 + pad_y))
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .draw()
            .map_err(err)?;
        for (i, s) in self.series.iter().enumerate() {
            let colour = Palette99::pick(i).to_rgba();
            let pts: Vec<(f64, f64)> = s
                .points
                .iter()
                .copied()
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .collect();
            // The band: upper edge left to right, lower edge back, as one shaded polygon.
            let band: Vec<(f64, f64)> = s
                .points
                .iter()
                .zip(&s.band)
                .filter(|((x, _), (lo, hi))| x.is_finite() && lo.is_finite() && hi.is_finite())
                .map(|(&(x, _), &(_, hi))| (x, hi))
                .collect();
            if band.len() >= 2 {
                let lower = s
                    .points
                    .iter()
                    .zip(&s.band)
                    .filter(|((x, _), (lo, hi))| x.is_finite() && lo.is_finite() && hi.is_finite())
                    .map(|(&(x, _), &(lo, _))| (x, lo))
                    .rev();
                let poly: Vec<(f64, f64)> = band.into_iter().chain(lower).collect();
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        poly,
                        colour.mix(0.15).filled(),
                    )))
                    .map_err(err)?;
            }
            chart
                .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
                .map_err(err)?
                .label(&s.label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                });
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 3, colour.filled())))
                .map_err(err)?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(self.legend_position())
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_svg_with_every_series_label() {
        let dir = std::env::temp_dir().join(format!("eval-fig-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let chart = LineChart {
            title: "Average TVD vs noise".into(),
            x_label: "noise η".into(),
            y_label: "TVD".into(),
            series: vec![
                Series {
                    label: "b = 5".into(),
                    points: vec![(0.0, 0.3), (1.0, 0.4), (1.5, 0.5)],
                    band: vec![(0.25, 0.35), (0.35, 0.45), (0.45, 0.55)],
                },
                Series {
                    label: "b = 12".into(),
                    points: vec![(0.0, 0.6), (1.0, 0.7), (1.5, 0.75)],
                    band: Vec::new(),
                },
            ],
        };
        let out = chart.render(&dir.join("fig")).unwrap();
        let svg = std::fs::read_to_string(&out.svg).unwrap();
        assert!(svg.contains("b = 5") && svg.contains("b = 12") && svg.contains("Average TVD"));
        let bytes = std::fs::read(out.png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        if std::env::var_os("KEEP_FIG").is_none() {
            std::fs::remove_dir_all(&dir).unwrap();
        }
    }
}

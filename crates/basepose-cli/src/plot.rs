//! PNG line plots (plotters' bitmap backend). Text uses Noto Sans embedded from the
//! `ttf-noto-sans` crate, so no system font library is needed.

use std::path::Path;

use plotters::prelude::*;

use crate::fail::Fail;

/// One curve: a value per x (non-finite or non-positive values are not drawn: log axis).
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend entry.
    pub name: String,
    /// y per x.
    pub values: Vec<f64>,
}

/// One panel: a title, the y axis label and its curves.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Caption.
    pub title: String,
    /// y axis label.
    pub y_label: String,
    /// Curves, drawn in the palette's order.
    pub series: Vec<Series>,
}

const COLOURS: [RGBColor; 4] = [RGBColor(200, 30, 30), RGBColor(20, 90, 200), RGBColor(0, 0, 0), GREEN];

/// Writes a PNG of two panels side by side sharing the x values, log y axes.
pub fn two_panels(path: &Path, title: &str, x_label: &str, x: &[f64], panels: [Panel; 2]) -> Result<(), Fail> {
    let fail = |e: &dyn std::fmt::Display| Fail::processing(format!("plot {}: {e}", path.display()));
    plotters::style::register_font("sans-serif", FontStyle::Normal, ttf_noto_sans::REGULAR)
        .map_err(|_| fail(&"the embedded font is not a valid TTF"))?;
    let root = BitMapBackend::new(path, (1400, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(&e))?;
    let body = root.titled(title, ("sans-serif", 24)).map_err(|e| fail(&e))?;
    let (x0, x1) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
    let (x0, x1) = if x1 > x0 { (x0, x1) } else { (x0 - 0.25, x0 + 0.25) };
    for (area, panel) in body.split_evenly((1, 2)).iter().zip(panels) {
        let drawn = |s: &Series| -> Vec<(f64, f64)> {
            x.iter()
                .zip(&s.values)
                .filter(|(_, y)| y.is_finite() && **y > 0.0)
                .map(|(a, b)| (*a, *b))
                .collect()
        };
        let all: Vec<f64> = panel.series.iter().flat_map(&drawn).map(|p| p.1).collect();
        let (lo, hi) = all
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        let (lo, hi) = if lo.is_finite() {
            (lo / 2.0, hi * 2.0)
        } else {
            (1e-3, 1.0)
        };
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, (lo..hi).log_scale())
            .map_err(|e| fail(&e))?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(&panel.y_label)
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 16))
            .draw()
            .map_err(|e| fail(&e))?;
        for (k, s) in panel.series.iter().enumerate() {
            let colour = COLOURS[k % COLOURS.len()];
            let pts = drawn(s);
            chart
                .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
                .map_err(|e| fail(&e))?
                .label(s.name.as_str())
                .legend(move |(lx, ly)| PathElement::new(vec![(lx, ly), (lx + 24, ly)], colour.stroke_width(2)));
            chart
                .draw_series(pts.into_iter().map(|p| Circle::new(p, 3, colour.filled())))
                .map_err(|e| fail(&e))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .label_font(("sans-serif", 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| fail(&e))?;
    }
    root.present().map_err(|e| fail(&e))?;
    Ok(())
}

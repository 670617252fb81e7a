//! Minimal log-log SVG line plots for the report (no plotting dependency).

pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
}

const COLORS: [&str; 6] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf",
];

fn decade_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let (a, b) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    (a..=b).map(|e| 10f64.powi(e)).collect()
}

/// Write a log-log plot of `series` to `path`.
pub fn loglog(path: &std::path::Path, title: &str, xlabel: &str, ylabel: &str, series: &[Series]) {
    plot(path, title, xlabel, ylabel, series, true)
}

/// Linear x, logarithmic y.
pub fn semilogy(
    path: &std::path::Path,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
) {
    plot(path, title, xlabel, ylabel, series, false)
}

fn plot(
    path: &std::path::Path,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
    logx: bool,
) {
    let (w, h, ml, mr, mt, mb) = (640.0, 420.0, 70.0, 170.0, 40.0, 50.0);
    let pts: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .filter(|p| (p.0 > 0.0 || !logx) && p.1 > 0.0)
        .collect();
    if pts.is_empty() {
        return;
    }
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in &pts {
        x0 = x0.min(p.0);
        x1 = x1.max(p.0);
        y0 = y0.min(p.1);
        y1 = y1.max(p.1);
    }
    let (x0, x1) = if logx {
        (
            10f64.powf(x0.log10().floor()),
            10f64.powf(x1.log10().ceil()),
        )
    } else {
        (x0.min(0.0), x1.max(x0 + 1.0))
    };
    let fx = |x: f64| if logx { x.log10() } else { x };
    let (y0, y1) = (
        10f64.powf(y0.log10().floor()),
        10f64.powf(y1.log10().ceil()),
    );
    let sx = |x: f64| ml + (fx(x) - fx(x0)) / (fx(x1) - fx(x0)) * (w - ml - mr);
    let sy = |y: f64| h - mb - (y.log10() - y0.log10()) / (y1.log10() - y0.log10()) * (h - mt - mb);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>\n<text x=\"{}\" y=\"20\" text-anchor=\"middle\" font-size=\"14\">{title}</text>\n",
        (w - mr + ml) / 2.0
    );
    let xticks: Vec<f64> = if logx {
        decade_ticks(x0, x1)
    } else {
        let step = 10f64.powf(((x1 - x0) / 5.0).log10().floor()) * 5.0;
        (0..=((x1 - x0) / step) as usize)
            .map(|k| x0 + step * k as f64)
            .collect()
    };
    for t in xticks {
        let x = sx(t);
        s += &format!("<line x1=\"{x:.1}\" y1=\"{mt}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"#ddd\"/><text x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n", h - mb, h - mb + 16.0, if logx { format!("{t:e}") } else { format!("{t}") });
    }
    for t in decade_ticks(y0, y1) {
        let y = sy(t);
        s += &format!("<line x1=\"{ml}\" y1=\"{y:.1}\" x2=\"{}\" y2=\"{y:.1}\" stroke=\"#ddd\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{t:e}</text>\n", w - mr, ml - 4.0, y + 4.0);
    }
    s += &format!(
        "<rect x=\"{ml}\" y=\"{mt}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"black\"/>\n",
        w - ml - mr,
        h - mt - mb
    );
    s += &format!(
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{xlabel}</text>\n",
        (w - mr + ml) / 2.0,
        h - 10.0
    );
    s += &format!("<text x=\"16\" y=\"{}\" text-anchor=\"middle\" transform=\"rotate(-90 16 {})\">{ylabel}</text>\n", (h - mb + mt) / 2.0, (h - mb + mt) / 2.0);
    for (k, se) in series.iter().enumerate() {
        let c = COLORS[k % COLORS.len()];
        let path: Vec<String> = se
            .points
            .iter()
            .filter(|p| (p.0 > 0.0 || !logx) && p.1 > 0.0)
            .map(|p| format!("{:.1},{:.1}", sx(p.0), sy(p.1)))
            .collect();
        s += &format!(
            "<polyline points=\"{}\" fill=\"none\" stroke=\"{c}\" stroke-width=\"2\"/>\n",
            path.join(" ")
        );
        for p in se
            .points
            .iter()
            .filter(|p| (p.0 > 0.0 || !logx) && p.1 > 0.0 && se.points.len() < 60)
        {
            s += &format!(
                "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"3\" fill=\"{c}\"/>\n",
                sx(p.0),
                sy(p.1)
            );
        }
        let ly = mt + 16.0 + 18.0 * k as f64;
        s += &format!("<line x1=\"{}\" y1=\"{ly}\" x2=\"{}\" y2=\"{ly}\" stroke=\"{c}\" stroke-width=\"2\"/><text x=\"{}\" y=\"{}\">{}</text>\n", w - mr + 10.0, w - mr + 30.0, w - mr + 34.0, ly + 4.0, se.label);
    }
    s += "</svg>\n";
    std::fs::write(path, s).expect("write plot");
}

/// Least-squares slope of log y against log x.
pub fn fitted_exponent(points: &[(f64, f64)]) -> f64 {
    let l: Vec<(f64, f64)> = points.iter().map(|p| (p.0.ln(), p.1.ln())).collect();
    let n = l.len() as f64;
    let (mx, my) = (
        l.iter().map(|p| p.0).sum::<f64>() / n,
        l.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxy: f64 = l.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = l.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}

//! The experiment's figures, as PNG and SVG: the steps-to-success
//! distributions of successful rollouts per policy (the paper's Fig. 5), the
//! camera-distance distributions likewise, and the success rates.
//!
//! The distribution figures have one panel per environment (row) and tier
//! (column); inside a panel each policy has its own histogram with its own
//! horizontal axis, since GridSearch runs up to ~15x more steps than AVPLUG
//! (the paper's Fig. 5 scales its axes the same way).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::experiment::bootstrap::BootstrapOptions;
use crate::experiment::report::Report;
use crate::experiment::RolloutRow;
use crate::plot::{self, Format, FONT};
use crate::stats::quantile;
use crate::{Error, Result};

/// File stem of the steps-to-success figure.
pub const STEPS_FIGURE: &str = "fig5_steps";
/// File stem of the distance figure.
pub const DISTANCE_FIGURE: &str = "distance";
/// File stem of the success-rate figure.
pub const SUCCESS_FIGURE: &str = "success";

/// Pixel size of one distribution panel (width, height).
const PANEL: (u32, u32) = (440, 420);
/// Width of the success figure's legend column.
const LEGEND_WIDTH: u32 = 130;
/// Height of a figure's title band.
const TITLE_BAND: u32 = 50;

type DrawResult = std::result::Result<(), String>;

/// A linear axis with ticks exactly where the figure wants them (plotters'
/// `with_key_points` loses the label formatting of `f64` ranges). `lo` is
/// drawn at the axis's start (left, bottom) and `hi` at its end; `lo > hi`
/// runs the values the other way (polar angles down a picture).
#[derive(Clone)]
pub(crate) struct TickedAxis {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
}

impl TickedAxis {
    pub(crate) fn new(lo: f64, hi: f64, ticks: Vec<f64>) -> TickedAxis {
        TickedAxis { lo, hi, ticks }
    }
}

impl Ranged for TickedAxis {
    type FormatOption = plotters::coord::ranged1d::DefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let span = limit.1 - limit.0;
        if span == 0 || self.hi == self.lo || !(self.hi - self.lo).is_finite() {
            return limit.1;
        }
        limit.0 + (span as f64 * (value - self.lo) / (self.hi - self.lo) + 1e-3).floor() as i32
    }

    fn key_points<Hint: plotters::coord::ranged1d::KeyPointHint>(&self, _hint: Hint) -> Vec<f64> {
        self.ticks.clone()
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

fn msg<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// The rows arranged as the figures show them.
struct Cells {
    envs: Vec<String>,
    tiers: Vec<u32>,
    policies: Vec<String>,
    /// (env, tier, policy) -> rollouts run and the successful rollouts' rows.
    cells: HashMap<(String, u32, String), (usize, Vec<RolloutRow>)>,
    /// The object set's name, when the tier-0 cells come from one.
    set: Option<String>,
}

impl Cells {
    fn of(rows: &[RolloutRow]) -> Cells {
        let mut envs: Vec<String> = Vec::new();
        let mut tiers: Vec<u32> = Vec::new();
        let mut policies: Vec<String> = Vec::new();
        let mut cells: HashMap<(String, u32, String), (usize, Vec<RolloutRow>)> = HashMap::new();
        for r in rows {
            if !envs.contains(&r.env) {
                envs.push(r.env.clone());
            }
            if !tiers.contains(&r.tier) {
                tiers.push(r.tier);
            }
            if !policies.contains(&r.policy) {
                policies.push(r.policy.clone());
            }
            let cell = cells.entry((r.env.clone(), r.tier, r.policy.clone())).or_default();
            cell.0 += 1;
            if r.success {
                cell.1.push(r.clone());
            }
        }
        tiers.sort_unstable();
        let set = rows.iter().find_map(|r| r.objects.clone());
        Cells { envs, tiers, policies, cells, set }
    }

    fn has_cell(&self, env: &str, tier: u32) -> bool {
        self.policies.iter().any(|p| self.cells.contains_key(&(env.to_string(), tier, p.clone())))
    }
}

fn panel_title(env: &str, tier: u32, set: Option<&str>) -> String {
    if let (0, Some(set)) = (tier, set) {
        format!("{env}, set {set}")
    } else if tier == 0 {
        format!("{env}, own objects")
    } else {
        format!("{env}, tier {tier}")
    }
}

fn short_cell_label(env: &str, tier: u32) -> String {
    if tier == 0 {
        env.to_string()
    } else {
        format!("{env} {tier}")
    }
}

/// The colour of the `index`-th policy, AVPLUG blue and GridSearch orange
/// where those are the policies.
fn policy_color(policy: &str, index: usize) -> RGBColor {
    match policy {
        "avplug" => RGBColor(31, 119, 180),
        "gridsearch" => RGBColor(230, 120, 20),
        "visibility" => RGBColor(44, 160, 44),
        _ => {
            let c = Palette99::pick(index + 3).to_rgba();
            RGBColor(c.0, c.1, c.2)
        }
    }
}

/// Tick positions at multiples of a 1-2-5 step (at least `min_step`) over
/// [0, max], at most about 6.
fn nice_ticks(max: f64, min_step: f64) -> Vec<f64> {
    let max = if max.is_finite() && max > 0.0 { max } else { 1.0 };
    let mut step = 10f64.powf((max / 6.0).log10().floor()).max(min_step);
    let mut k = 0;
    while max / step > 6.0 {
        step *= [2.0, 2.5, 2.0][k % 3];
        k += 1;
    }
    (0..).map(|i| i as f64 * step).take_while(|t| *t <= max + 1e-9 * step).collect()
}

/// Whole-number ticks over [0, max].
fn int_ticks(max: f64) -> Vec<f64> {
    nice_ticks(max, 1.0)
}

/// Histogram bins: (lower edge, bin width, counts).
fn histogram(values: &[f64], discrete: bool) -> (f64, f64, Vec<usize>) {
    let max = values.iter().copied().fold(0.0f64, f64::max);
    let (lo, width, bins) = if discrete {
        // Bins centred on whole steps.
        let width = ((max + 1.0) / 30.0).ceil().max(1.0);
        let bins = (((max + 1.0) / width).ceil() as usize).max(5);
        (-0.5, width, bins)
    } else {
        let hi = if max > 0.0 { max * 1.02 } else { 0.1 };
        (0.0, hi / 20.0, 20)
    };
    let mut counts = vec![0usize; bins];
    for v in values {
        let b = (((v - lo) / width).floor().max(0.0) as usize).min(bins - 1);
        counts[b] += 1;
    }
    (lo, width, counts)
}

/// The largest font size up to `max` at which `text` fits across `area`.
fn fitted_size<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>, text: &str, max: u32,
) -> std::result::Result<u32, String> {
    let width = area.dim_in_pixel().0;
    let mut size = max;
    while size > 9 {
        let (w, _) = area.estimate_text_size(text, &TextStyle::from((FONT, size).into_font())).map_err(msg)?;
        if w + 12 <= width {
            break;
        }
        size -= 1;
    }
    Ok(size)
}

/// One policy's histogram in `area`.
fn draw_histogram<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>, policy: &str, color: RGBColor, run: usize, successes: &[f64], discrete: bool,
    x_desc: &str,
) -> DrawResult {
    let mut sorted = successes.to_vec();
    sorted.sort_by(f64::total_cmp);
    let median = quantile(&sorted, 0.5);
    let caption = match median {
        Some(m) if discrete => format!("{policy}: {} of {run} succeeded, median {m:.1}", sorted.len()),
        Some(m) => format!("{policy}: {} of {run} succeeded, median {m:.2} m", sorted.len()),
        None => format!("{policy}: 0 of {run} succeeded"),
    };
    if sorted.is_empty() {
        let (w, h) = area.dim_in_pixel();
        area.draw(&Text::new(caption, (10, 4), (FONT, 14).into_font().color(&color))).map_err(msg)?;
        let note = "no successful rollouts";
        area.draw(&Text::new(note, (w as i32 / 2 - 80, h as i32 / 2), (FONT, 15).into_font().color(&BLACK.mix(0.6))))
            .map_err(msg)?;
        return Ok(());
    }
    let (lo, width, counts) = histogram(&sorted, discrete);
    let hi = lo + width * counts.len() as f64;
    let top = *counts.iter().max().unwrap_or(&1) as f64 * 1.12 + 0.5;
    let x_ticks = if discrete { int_ticks(hi) } else { Vec::new() };
    let y_ticks = int_ticks(top);
    let mut builder = ChartBuilder::on(area);
    builder
        .margin(6)
        .margin_right(16)
        .caption(caption, (FONT, 14).into_font().color(&color))
        .x_label_area_size(34)
        .y_label_area_size(44);
    let x_ticks = if discrete { x_ticks } else { nice_ticks(hi, 0.0) };
    let mut chart = builder
        .build_cartesian_2d(TickedAxis::new(lo, hi, x_ticks), TickedAxis::new(0.0, top, y_ticks))
        .map_err(msg)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_desc(x_desc)
        .y_desc("rollouts")
        .label_style((FONT, 12))
        .axis_desc_style((FONT, 12))
        .x_label_formatter(&|x| if discrete { format!("{x:.0}") } else { format!("{}", (x * 1e6).round() / 1e6) })
        .y_label_formatter(&|y| format!("{y:.0}"))
        .draw()
        .map_err(msg)?;
    chart
        .draw_series(counts.iter().enumerate().filter(|(_, c)| **c > 0).map(|(b, c)| {
            let x0 = lo + width * b as f64;
            Rectangle::new([(x0, 0.0), (x0 + width, *c as f64)], color.mix(0.8).filled())
        }))
        .map_err(msg)?;
    Ok(())
}

/// A distribution figure: a panel per (env, tier), a histogram per policy.
fn draw_distributions<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>, cells: &Cells, title: &str, value: fn(&RolloutRow) -> f64, discrete: bool,
    x_desc: &str,
) -> DrawResult {
    root.fill(&WHITE).map_err(msg)?;
    let body = root.titled(title, (FONT, fitted_size(root, title, 22)?)).map_err(msg)?;
    let panels = body.split_evenly((cells.envs.len().max(1), cells.tiers.len().max(1)));
    for (e, env) in cells.envs.iter().enumerate() {
        for (t, &tier) in cells.tiers.iter().enumerate() {
            let panel = &panels[e * cells.tiers.len() + t];
            let inner = panel
                .margin(4, 4, 4, 4)
                .titled(&panel_title(env, tier, cells.set.as_deref()), (FONT, 17))
                .map_err(msg)?;
            if !cells.has_cell(env, tier) {
                let (w, h) = inner.dim_in_pixel();
                inner
                    .draw(&Text::new(
                        "not run",
                        (w as i32 / 2 - 25, h as i32 / 2),
                        (FONT, 15).into_font().color(&BLACK.mix(0.6)),
                    ))
                    .map_err(msg)?;
                continue;
            }
            let parts = inner.split_evenly((cells.policies.len(), 1));
            for (p, policy) in cells.policies.iter().enumerate() {
                let (run, ok) =
                    cells.cells.get(&(env.clone(), tier, policy.clone())).map_or((0, &[][..]), |c| (c.0, &c.1[..]));
                let values: Vec<f64> = ok.iter().map(value).collect();
                draw_histogram(&parts[p], policy, policy_color(policy, p), run, &values, discrete, x_desc)?;
            }
        }
    }
    Ok(())
}

/// The success-rate figure: a group of bars per (env, tier), one per policy.
fn draw_success<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, cells: &Cells) -> DrawResult {
    root.fill(&WHITE).map_err(msg)?;
    let mut groups: Vec<(String, u32)> = Vec::new();
    for env in &cells.envs {
        for &tier in &cells.tiers {
            if cells.has_cell(env, tier) {
                groups.push((env.clone(), tier));
            }
        }
    }
    let n = groups.len().max(1) as f64;
    let centres: Vec<f64> = (0..groups.len()).map(|i| i as f64 + 0.5).collect();
    let (w, _) = root.dim_in_pixel();
    let (plot_area, legend_area) = root.split_horizontally(w.saturating_sub(LEGEND_WIDTH));
    let mut chart = ChartBuilder::on(&plot_area)
        .margin(12)
        .caption("Success rate per environment and tier", (FONT, 22))
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(
            TickedAxis::new(0.0, n, centres),
            TickedAxis::new(0.0, 1.18, vec![0.0, 0.2, 0.4, 0.6, 0.8, 1.0]),
        )
        .map_err(msg)?;
    let labels: Vec<String> = groups.iter().map(|(e, t)| short_cell_label(e, *t)).collect();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .y_desc("successful rollouts / rollouts")
        .label_style((FONT, 13))
        .axis_desc_style((FONT, 13))
        .x_label_formatter(&|x| labels.get(x.floor().max(0.0) as usize).cloned().unwrap_or_default())
        .y_label_formatter(&|y| format!("{:.0} %", y * 100.0))
        .draw()
        .map_err(msg)?;
    let width = 0.8 / cells.policies.len().max(1) as f64;
    for (p, policy) in cells.policies.iter().enumerate() {
        let color = policy_color(policy, p);
        let mut bars = Vec::new();
        let mut notes = Vec::new();
        for (g, (env, tier)) in groups.iter().enumerate() {
            if let Some((run, ok)) = cells.cells.get(&(env.clone(), *tier, policy.clone())) {
                let rate = if *run == 0 { 0.0 } else { ok.len() as f64 / *run as f64 };
                let x0 = g as f64 + 0.1 + width * p as f64;
                bars.push(Rectangle::new([(x0, 0.0), (x0 + width, rate)], color.mix(0.85).filled()));
                notes.push(Text::new(format!("{}/{run}", ok.len()), (x0 + 0.02, rate + 0.05), (FONT, 12).into_font()));
            }
        }
        chart.draw_series(bars).map_err(msg)?;
        chart.draw_series(notes).map_err(msg)?;
        let y = 70 + 26 * p as i32;
        legend_area.draw(&Rectangle::new([(10, y - 7), (26, y + 7)], color.filled())).map_err(msg)?;
        legend_area.draw(&Text::new(policy.as_str(), (34, y - 8), (FONT, 15).into_font())).map_err(msg)?;
    }
    Ok(())
}

/// Draws one figure into `stem` with both formats' extensions.
fn write_both(
    stem: &Path, size: (u32, u32), draw_png: impl Fn(&DrawingArea<BitMapBackend<'_>, Shift>) -> DrawResult,
    draw_svg: impl Fn(&DrawingArea<SVGBackend<'_>, Shift>) -> DrawResult,
) -> Result<Vec<PathBuf>> {
    plot::ensure_fonts()?;
    let mut written = Vec::new();
    for format in Format::ALL {
        let path = plot::path_for(stem, format);
        let figure_error = |message: String| Error::Figure { path: path.clone(), message };
        match format {
            Format::Png => {
                let root = BitMapBackend::new(&path, size).into_drawing_area();
                draw_png(&root).map_err(figure_error)?;
                root.present().map_err(plot::draw_error(&path))?;
            }
            Format::Svg => {
                let root = SVGBackend::new(&path, size).into_drawing_area();
                draw_svg(&root).map_err(figure_error)?;
                root.present().map_err(plot::draw_error(&path))?;
            }
        }
        written.push(path);
    }
    Ok(written)
}

/// Writes the figures of `rows` into `dir`: `fig5_steps`, `distance` and
/// `success`, each as `.png` and `.svg`. Returns the files written.
pub fn write_figures(dir: &Path, rows: &[RolloutRow]) -> Result<Vec<PathBuf>> {
    if rows.is_empty() {
        return Err(Error::invalid("figures", "there are no rollout rows to draw"));
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let cells = Cells::of(rows);
    let size = (PANEL.0 * cells.tiers.len() as u32, TITLE_BAND + PANEL.1 * cells.envs.len() as u32);
    let mut written = Vec::new();
    // (file, title, value, discrete, axis label)
    type Distribution<'a> = (&'a str, &'a str, fn(&RolloutRow) -> f64, bool, &'a str);
    let distributions: [Distribution; 2] = [
        (
            STEPS_FIGURE,
            "Steps to success of successful rollouts (cf. the paper's Fig. 5; own axis per policy)",
            |r| r.steps as f64,
            true,
            "steps",
        ),
        (
            DISTANCE_FIGURE,
            "Camera distance travelled in successful rollouts (own axis per policy)",
            |r| r.distance_m,
            false,
            "distance [m]",
        ),
    ];
    for (file, title, value, integral, axis) in distributions {
        written.extend(write_both(
            &dir.join(file),
            size,
            |root| draw_distributions(root, &cells, title, value, integral, axis),
            |root| draw_distributions(root, &cells, title, value, integral, axis),
        )?);
    }
    let groups = cells.envs.len() * cells.tiers.len();
    let success_size = ((150 * groups as u32 + 100 + LEGEND_WIDTH).max(700), 520);
    written.extend(write_both(
        &dir.join(SUCCESS_FIGURE),
        success_size,
        |root| draw_success(root, &cells),
        |root| draw_success(root, &cells),
    )?);
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(env: &str, tier: u32, policy: &str, index: usize, success: bool, steps: usize) -> RolloutRow {
        RolloutRow {
            env: env.into(),
            tier,
            objects: None,
            policy: policy.into(),
            scene_index: index,
            seed: index as u64,
            success,
            steps,
            align_steps: 0,
            distance_m: steps as f64 * 0.07,
            align_distance_m: 0.2,
            attempts: 1,
            planning_ms: 10.0,
            initial_view_deg: [45.0, 0.0],
            occluded_start: true,
            scene_redraws: 0,
            start: None,
            repeat: None,
            profile: Default::default(),
            ended: if success { "grasp succeeded".into() } else { "horizon".into() },
        }
    }

    /// 2 envs x 3 tiers x 2 policies; counter tier 3 GridSearch never succeeds.
    fn rows() -> Vec<RolloutRow> {
        let mut v = Vec::new();
        for env in ["tabletop", "counter"] {
            for tier in 1..=3 {
                for i in 0..12 {
                    v.push(row(env, tier, "avplug", i, true, i % 3));
                    let ok = !(env == "counter" && tier == 3);
                    v.push(row(env, tier, "gridsearch", i, ok, i * 7 % 40));
                }
            }
        }
        v
    }

    #[test]
    fn histogram_bins_count_every_value_once() {
        let (lo, w, counts) = histogram(&[0.0, 0.0, 1.0, 3.0], true);
        assert_eq!((lo, w), (-0.5, 1.0));
        assert_eq!(counts, vec![2, 1, 0, 1, 0]);
        let (_, w, counts) = histogram(&[0.0, 59.0, 119.0], true);
        assert_eq!(w, 4.0);
        assert_eq!(counts.iter().sum::<usize>(), 3);
        assert_eq!(counts[29], 1, "the largest value falls in the last bin");
        let (lo, _, counts) = histogram(&[0.0, 0.5, 1.0], false);
        assert_eq!(lo, 0.0);
        assert_eq!((counts[0], counts[9], counts[19]), (1, 1, 1));
        assert_eq!(int_ticks(4.5), vec![0.0, 1.0, 2.0, 3.0, 4.0]);
        assert_eq!(int_ticks(40.0), vec![0.0, 10.0, 20.0, 30.0, 40.0]);
        assert_eq!(int_ticks(0.6), vec![0.0]);
        let close = |a: Vec<f64>, b: &[f64]| a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
        assert!(close(nice_ticks(1.23, 0.0), &[0.0, 0.5, 1.0]));
        assert!(close(nice_ticks(0.09, 0.0), &[0.0, 0.02, 0.04, 0.06, 0.08]));
        assert!(close(nice_ticks(3.07, 0.0), &[0.0, 1.0, 2.0, 3.0]));
    }

    #[test]
    fn figures_are_written_as_png_of_the_grid_size_and_svg_with_the_panel_titles() {
        let dir = tempfile::tempdir().unwrap();
        let written = write_figures(dir.path(), &rows()).unwrap();
        assert_eq!(written.len(), 6);
        for stem in [STEPS_FIGURE, DISTANCE_FIGURE] {
            let png = image::open(dir.path().join(format!("{stem}.png"))).unwrap().to_rgb8();
            assert_eq!(png.dimensions(), (3 * PANEL.0, TITLE_BAND + 2 * PANEL.1));
            let blue = png.pixels().filter(|p| p[2] > 150 && p[0] < 120).count();
            let orange = png.pixels().filter(|p| p[0] > 200 && p[2] < 120 && p[1] > 90).count();
            assert!(blue > 2000 && orange > 2000, "{stem}: {blue} blue and {orange} orange bar pixels");
            let svg = std::fs::read_to_string(dir.path().join(format!("{stem}.svg"))).unwrap();
            assert!(svg.starts_with("<svg"), "{stem}.svg is not SVG");
            for title in ["tabletop, tier 1", "tabletop, tier 3", "counter, tier 2", "counter, tier 3"] {
                assert!(svg.contains(title), "{stem}.svg lacks the panel title {title}");
            }
            // The cell without successes is drawn, empty.
            assert!(svg.contains("gridsearch: 0 of 12 succeeded") && svg.contains("no successful rollouts"), "{stem}");
        }
        let success = image::open(dir.path().join("success.png")).unwrap().to_rgb8();
        let dark = success.pixels().filter(|p| p[0] < 100 && p[1] < 100 && p[2] < 100).count();
        assert!(dark > 500, "the success figure is blank");
        let svg = std::fs::read_to_string(dir.path().join("success.svg")).unwrap();
        assert!(svg.contains("counter 3") && svg.contains("0/12") && svg.contains("12/12"));
    }

    #[test]
    fn a_single_cell_with_no_success_at_all_is_drawn_not_refused() {
        let dir = tempfile::tempdir().unwrap();
        let rows = vec![row("counter", 2, "avplug", 0, false, 212), row("counter", 2, "avplug", 1, false, 212)];
        write_figures(dir.path(), &rows).unwrap();
        let png = image::open(dir.path().join("fig5_steps.png")).unwrap().to_rgb8();
        assert_eq!(png.dimensions(), (PANEL.0, TITLE_BAND + PANEL.1));
        let text = png.pixels().filter(|p| p[0] < 128).count();
        assert!(text > 200, "the empty panel has no text");
        assert!(write_figures(dir.path(), &[]).is_err());
    }
}

/// [`crate::experiment::report::write_report`] and the figures: the summary
/// files and `fig5_steps`, `distance` and `success` (PNG and SVG) in `dir`.
pub fn write_report(
    dir: &Path, rows: &[RolloutRow], missing: &[crate::experiment::MissingCell], options: &BootstrapOptions,
) -> Result<Report> {
    let mut report = crate::experiment::report::write_report(dir, rows, missing, options)?;
    report.figures = write_figures(dir, rows)?;
    Ok(report)
}

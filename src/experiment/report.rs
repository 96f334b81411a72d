//! An experiment folder's reports: `summary.md`, `summary.csv` and
//! `summary.json`, written the same way by `avplug experiment` and by
//! `avplug merge` (which add the figures, `plot::results::write_report`).

use std::path::{Path, PathBuf};

use crate::experiment::batch::MissingCell;
use crate::experiment::bootstrap::BootstrapOptions;
use crate::experiment::profile::{profile, Profile};
use crate::experiment::summary::{summarize_with, to_csv, to_markdown, SummaryRow};
use crate::experiment::RolloutRow;
use crate::{Error, Result};

/// `summary.json`: the table's cells and where the rows' time went.
#[derive(serde::Serialize)]
struct SummaryFile<'a> {
    cells: &'a [SummaryRow],
    /// Cells the batch could not complete.
    missing: &'a [MissingCell],
    profile: Profile,
}

/// The experiment folder's list of incomplete cells (absent when every cell ran).
pub const MISSING_FILE: &str = "missing_cells.json";

/// Reads `dir`'s [`MISSING_FILE`] (none when it is absent).
pub fn read_missing(dir: &Path) -> Result<Vec<MissingCell>> {
    let path = dir.join(MISSING_FILE);
    match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str(&text).map_err(|e| Error::bad_file(&path, e.to_string())),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Vec::new()),
        Err(e) => Err(Error::io(&path, e)),
    }
}

/// Writes `missing` into `dir`'s [`MISSING_FILE`], or removes the file when there are none.
pub fn write_missing(dir: &Path, missing: &[MissingCell]) -> Result<()> {
    let path = dir.join(MISSING_FILE);
    if missing.is_empty() {
        return match std::fs::remove_file(&path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(Error::io(&path, e)),
            _ => Ok(()),
        };
    }
    let text = serde_json::to_string_pretty(missing).map_err(|e| Error::invalid("missing cells", e.to_string()))?;
    std::fs::write(&path, text).map_err(|e| Error::io(&path, e))
}

/// The section of `summary.md` on incomplete cells (empty when every cell ran).
fn missing_note(missing: &[MissingCell]) -> String {
    if missing.is_empty() {
        return String::new();
    }
    let mut s = String::from("\nIncomplete cells (their table rows, if any, cover only the scenes that ran):\n\n");
    for m in missing {
        s.push_str(&format!("- {}\n", m.describe()));
    }
    s
}

/// What [`write_report`] wrote.
#[derive(Debug, Clone)]
pub struct Report {
    /// The summary table.
    pub summary: Vec<SummaryRow>,
    /// `summary.md`'s text: the table and a note on how it was computed.
    pub markdown: String,
    /// The summary files.
    pub summary_files: Vec<PathBuf>,
    /// The figure files (none: the figures are `plot::results`').
    pub figures: Vec<PathBuf>,
}

/// The note under the Markdown table.
fn method_note(options: &BootstrapOptions) -> String {
    format!(
        "Medians and IQRs over successful rollouts; [{:.0} % CI]: percentile bootstrap of the median, {} resamples, seeded from the experiment seed {} and the cell.\n",
        options.level * 100.0,
        options.resamples,
        options.seed
    )
}

/// The note under a table with cells of the physical protocol.
const PER_START_NOTE: &str = "Cells of the physical protocol (Table II): medians, IQRs and intervals are over one value per starting view, the mean steps (distance) of that start's successful repeats, as the paper averages AVPLUG's 3 runs per start; GridSearch runs once per start. Success counts every rollout. The paper's column there is its Table II.\n";

/// The note on cells the paper has no numbers for (the shelf, own object
/// sets), or nothing when it has them all.
fn unreported_note(summary: &[SummaryRow]) -> String {
    let mut cells: Vec<String> = Vec::new();
    for r in summary.iter().filter(|r| r.paper.is_none()) {
        let cell = crate::experiment::batch::cell_name(&r.env, r.tier, r.objects.as_deref());
        if !cells.contains(&cell) {
            cells.push(cell);
        }
    }
    if cells.is_empty() {
        String::new()
    } else {
        format!("The paper reports no numbers for {}: its column shows – there.\n", cells.join(", "))
    }
}

/// Summarises `rows` and writes the summary files into `dir`, with the
/// cells the batch could not complete (`missing`, also written to [`MISSING_FILE`]).
pub fn write_report(
    dir: &Path, rows: &[RolloutRow], missing: &[MissingCell], options: &BootstrapOptions,
) -> Result<Report> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let summary = summarize_with(rows, options)?;
    let mut markdown = format!("{}\n{}{}", to_markdown(&summary), method_note(options), unreported_note(&summary));
    if summary.iter().any(|r| r.per_start) {
        markdown.push_str(PER_START_NOTE);
    }
    markdown.push_str(&missing_note(missing));
    write_missing(dir, missing)?;
    let json = serde_json::to_string_pretty(&SummaryFile { cells: &summary, missing, profile: profile(rows) })
        .map_err(|e| Error::invalid("summary", e.to_string()))?;
    let mut summary_files = Vec::new();
    for (name, text) in
        [("summary.md", markdown.as_str()), ("summary.csv", to_csv(&summary).as_str()), ("summary.json", json.as_str())]
    {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|e| Error::io(&path, e))?;
        summary_files.push(path);
    }
    Ok(Report { summary, markdown, summary_files, figures: Vec::new() })
}

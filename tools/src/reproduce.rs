//! `tools reproduce`: run every scenario of [`crate::scenarios`] through the ForestryChassis FMU
//! (in parallel threads, with a progress bar), then the field studies of [`crate::field`]
//! (issue 18), and write one CSV per run, the figures and REPORT.md into the output folder.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

use crate::csv;
use crate::field;
use crate::figures::{self, RunResult};
use crate::importer::LogMessage;
use crate::metrics::{self, Metrics, ObstacleGeometry};
use crate::report;
use crate::scenarios::{self, Scenario};
use crate::simulate::{self, communication_steps, Fmu, Hooks, StartValue, Trajectory};

/// The FMU the scenarios run on.
pub const CHASSIS: &str = "ForestryChassis";

/// One finished run.
pub struct Run {
    pub scenario: Scenario,
    pub trajectory: Trajectory,
    pub metrics: Metrics,
    /// The FMU's log messages, in order.
    pub messages: Vec<LogMessage>,
    pub wall_time: Duration,
}

/// What `reproduce` wrote.
pub struct Outcome {
    pub runs: Vec<Run>,
    pub csv_files: Vec<PathBuf>,
    pub figures: Vec<PathBuf>,
    pub report: PathBuf,
    pub wall_time: Duration,
}

/// The value of parameter `name` in `scenario`: its start value, else the model description's.
pub fn parameter(fmu: &Fmu, scenario: &Scenario, name: &str) -> Option<f64> {
    let given = scenario.start_values.iter().rev().find(|(n, _)| n == name);
    match given.map(|(_, v)| v) {
        Some(StartValue::Real(v)) => Some(*v),
        Some(StartValue::Integer(v)) => Some(f64::from(*v)),
        Some(StartValue::Boolean(v)) => Some(if *v { 1.0 } else { 0.0 }),
        Some(StartValue::Text(t)) => t.parse().ok(),
        None => fmu.start_of(name),
    }
}

/// Run one scenario; messages go to `on_message` as they arrive and into the result.
fn run_one(fmu: &Fmu, scenario: &Scenario, bar: &ProgressBar) -> Result<Run, String> {
    let started = Instant::now();
    let messages = Mutex::new(Vec::new());
    let id = scenario.id;
    let progress = |n: u64| bar.inc(n);
    let hooks = Hooks {
        log: Box::new(|m: &LogMessage| {
            bar.suspend(|| eprintln!("{id}: {m}"));
            if let Ok(mut list) = messages.lock() {
                list.push(m.clone());
            }
        }),
        progress: Some(&progress),
        controller: match scenario.controller {
            Some(factory) => Some(factory()?),
            None => None,
        },
    };
    let trajectory = simulate::run(fmu, &scenario.experiment(), hooks)
        .map_err(|e| format!("scenario {id}: {e}"))?;
    let obstacle = ObstacleGeometry::from_parameters(&|name| parameter(fmu, scenario, name))?;
    let metrics =
        metrics::compute(&trajectory, &obstacle).map_err(|e| format!("scenario {id}: {e}"))?;
    Ok(Run {
        scenario: scenario.clone(),
        trajectory,
        metrics,
        messages: messages.into_inner().unwrap_or_default(),
        wall_time: started.elapsed(),
    })
}

/// Run `scenarios` on `threads` threads; the results keep the table's order.
pub fn run_all(fmu: &Fmu, scenarios: &[Scenario], threads: usize) -> Result<Vec<Run>, String> {
    let steps_per_run = |s: &Scenario| {
        let e = s.experiment();
        communication_steps(e.start_time, e.stop_time, e.output_interval).len() as u64
    };
    let total: u64 = scenarios.iter().map(steps_per_run).sum();
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix} [{bar:40.cyan/blue}] {percent:>3}% {pos}/{len} steps, {elapsed} ({eta} left)",
        )
        .map_err(|e| e.to_string())?
        .progress_chars("=> "),
    );
    bar.set_prefix(format!("{} runs", scenarios.len()));
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<Run, String>>>> =
        Mutex::new((0..scenarios.len()).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..threads.clamp(1, scenarios.len().max(1)) {
            scope.spawn(|| loop {
                let index = next.fetch_add(1, Ordering::Relaxed);
                let Some(scenario) = scenarios.get(index) else {
                    break;
                };
                let result = run_one(fmu, scenario, &bar);
                if let Ok(mut results) = results.lock() {
                    if let Some(slot) = results.get_mut(index) {
                        *slot = Some(result);
                    }
                }
            });
        }
    });
    bar.finish_and_clear();
    results
        .into_inner()
        .map_err(|_| "a scenario thread panicked".to_owned())?
        .into_iter()
        .zip(scenarios)
        .map(|(result, s)| result.unwrap_or_else(|| Err(format!("scenario {} did not run", s.id))))
        .collect()
}

/// Run every scenario on the unpacked FMU `fmu_dir/ForestryChassis/` and write the results into
/// `out`.
pub fn reproduce(fmu_dir: &Path, out: &Path, threads: usize) -> Result<Outcome, String> {
    let started = Instant::now();
    let fmu = Fmu::open(&fmu_dir.join(CHASSIS))?;
    let scenarios = scenarios::scenarios();
    let runs = run_all(&fmu, &scenarios, threads)?;
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let mut csv_files = Vec::new();
    for run in &runs {
        let path = out.join(format!("{}.csv", run.scenario.id));
        csv::write(&path, &run.trajectory)?;
        csv_files.push(path);
    }
    let results: Vec<RunResult<'_>> = runs
        .iter()
        .map(|r| RunResult {
            scenario: &r.scenario,
            trajectory: &r.trajectory,
            metrics: &r.metrics,
        })
        .collect();
    let mut figures = figures::write_all(out, &results)?;
    // The field studies of issue 18 (rough ground, side slope), after the paper's scenarios.
    let field_results = field::run_all(&fmu, threads)?;
    csv_files.extend(field::write_csvs(out, &field_results)?);
    figures.extend(field::figures(out, &field_results)?);
    let report = out.join("REPORT.md");
    let mut text = report::markdown(&report::Context {
        fmu: &fmu,
        runs: &runs,
        figures: &figures,
        wall_time: started.elapsed(),
    });
    text.push_str(&field::markdown(&field_results));
    std::fs::write(&report, text).map_err(|e| format!("cannot write {}: {e}", report.display()))?;
    Ok(Outcome {
        runs,
        csv_files,
        figures,
        report,
        wall_time: started.elapsed(),
    })
}

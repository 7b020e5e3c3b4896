//! The field studies of `tools reproduce` (issue 18): the paper's question, whether the
//! wheel-legs keep the body level and improve ride comfort, asked on the forest floor instead of
//! one 100 mm block. Every run goes through the FMUs (ForestryChassis, and LevelingController with
//! its terrain preview from the chassis' scanner for the closed loop), like the paper scenarios.
//!
//! * rough ground: ISO 8608 classes C, D, E (`terrain.roughness.class`), 1 m/s for 30 s, legs
//!   locked against the closed loop: ISO 2631-1 seat values (a_v, a_wz, VDV_z), the frames'
//!   a_wz, the peak joint pitch, the r.m.s. rear-frame pitch and roll; a bar chart per class;
//! * side slope: 10° and 15° cross slope (uphill on the left) with the paper's obstacle under the
//!   uphill (left) wheels only, at 0.42 m/s, tyres for slope work (μ = 0.8, C_α = 20 000 N/rad):
//!   rear-frame roll and the lateral load transfer over time, the margin 1 − max|LTR|;
//! * measured patch: `terrain.file` = the FMU's example `obstacle.asc`, 0.42 m/s, locked vs
//!   closed loop (the closed loop sees the grid through the scanner only).
//!
//! Seeds: every class here uses seed 1, so that the classes differ by their PSD level only (the
//! same random phases scaled; ISO 8608 classes are 6 dB apart).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use crate::csv;
use crate::leveling;
use crate::plot::{self, Figure, Panel, Series, PALETTE};
use crate::simulate::{self, Experiment, Fmu, Hooks, StartValue, Trajectory};

/// Output interval and communication step (s), as the paper scenarios.
const STEP: f64 = 0.0075;
/// The rough-ground seed every class uses (see the module documentation).
pub const ROUGH_SEED: i32 = 1;
/// The rough-ground runs: class name, `terrain.roughness.class` index.
pub const ROUGH_CLASSES: [(&str, i32); 3] = [("C", 3), ("D", 4), ("E", 5)];
pub const ROUGH_SPEED: f64 = 1.0;
pub const ROUGH_STOP: f64 = 30.0;
/// The side-slope runs' cross slopes (degrees).
pub const SIDE_SLOPES: [f64; 2] = [10.0, 15.0];
pub const SIDE_SPEED: f64 = 0.42;
pub const SIDE_STOP: f64 = 15.0;

/// Which study a run belongs to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Study {
    /// ISO 8608 class (name).
    Rough(&'static str),
    /// Cross slope (degrees).
    SideSlope(f64),
    /// The measured patch `obstacle.asc` of the FMU's resources.
    Patch,
}

/// One run of a study.
#[derive(Debug, Clone)]
pub struct FieldRun {
    pub id: String,
    pub study: Study,
    pub closed_loop: bool,
    pub stop_time: f64,
    pub start_values: Vec<(String, StartValue)>,
}

/// The example grid the chassis FMU ships (the paper's obstacle as an ESRI ASCII grid).
pub const PATCH: &str = "obstacle.asc";
pub const PATCH_SPEED: f64 = 0.42;
pub const PATCH_STOP: f64 = 15.0;

/// Every field run, in report order. `resources`: the unpacked chassis FMU's resources folder,
/// where the measured patch is read from (the runner passes no resource location, so the path
/// is absolute).
pub fn runs(resources: &Path) -> Vec<FieldRun> {
    let mut runs = Vec::new();
    for (class, index) in ROUGH_CLASSES {
        for closed_loop in [false, true] {
            runs.push(FieldRun {
                id: format!(
                    "rough{class}{}",
                    if closed_loop { "_closed" } else { "_locked" }
                ),
                study: Study::Rough(class),
                closed_loop,
                stop_time: ROUGH_STOP,
                start_values: vec![
                    ("drive.speed".into(), ROUGH_SPEED.into()),
                    ("obstacle.height".into(), 0.0.into()),
                    ("terrain.roughness.class".into(), index.into()),
                    ("terrain.roughness.seed".into(), ROUGH_SEED.into()),
                    ("legs.mode".into(), i32::from(closed_loop).into()),
                ],
            });
        }
    }
    for slope in SIDE_SLOPES {
        for closed_loop in [false, true] {
            runs.push(FieldRun {
                id: format!(
                    "sideSlope{slope}{}",
                    if closed_loop { "_closed" } else { "_locked" }
                ),
                study: Study::SideSlope(slope),
                closed_loop,
                stop_time: SIDE_STOP,
                start_values: vec![
                    ("drive.speed".into(), SIDE_SPEED.into()),
                    ("terrain.crossSlope".into(), slope.to_radians().into()),
                    ("tyre.friction".into(), 0.8.into()),
                    ("tyre.corneringStiffness".into(), 20_000.0.into()),
                    ("obstacle.fullWidth".into(), StartValue::Boolean(false)),
                    (
                        "obstacle.x".into(),
                        (SIDE_SPEED * crate::scenarios::FIRST_CONTACT_TIME
                            + crate::scenarios::FIRST_CONTACT_OFFSET)
                            .into(),
                    ),
                    ("legs.mode".into(), i32::from(closed_loop).into()),
                ],
            });
        }
    }
    let patch = resources.join(PATCH).display().to_string();
    for closed_loop in [false, true] {
        runs.push(FieldRun {
            id: format!("patch{}", if closed_loop { "_closed" } else { "_locked" }),
            study: Study::Patch,
            closed_loop,
            stop_time: PATCH_STOP,
            start_values: vec![
                ("drive.speed".into(), PATCH_SPEED.into()),
                // The grid is the obstacle: the built-in one is removed.
                ("obstacle.height".into(), 0.0.into()),
                ("terrain.file".into(), StartValue::Text(patch.clone())),
                ("tyre.contactRule".into(), 1.into()),
                ("legs.mode".into(), i32::from(closed_loop).into()),
            ],
        });
    }
    runs
}

/// What a field run measured.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FieldMetrics {
    /// ISO 2631-1 at the seat at the end of the run (m/s², VDV in m/s^1.75).
    pub seat_av: f64,
    pub seat_awz: f64,
    pub seat_vdvz: f64,
    pub front_awz: f64,
    pub rear_awz: f64,
    /// Peak |joint.pitch − joint.pitch(0)| (deg).
    pub peak_joint_pitch: f64,
    /// R.m.s. of the rear frame's pitch and roll about their start values (deg).
    pub rms_rear_pitch: f64,
    pub rms_rear_roll: f64,
    /// Largest |stability.lateralLoadTransfer|, and 1 minus it.
    pub max_ltr: f64,
    pub margin: f64,
}

fn last(trajectory: &Trajectory, name: &str) -> Result<f64, String> {
    trajectory
        .require(name)?
        .last()
        .copied()
        .ok_or_else(|| format!("`{name}` is empty"))
}

/// Peak and r.m.s. of a column about its first value (degrees when `degrees`).
fn about_start(trajectory: &Trajectory, name: &str) -> Result<(f64, f64), String> {
    let column = trajectory.require(name)?;
    let start = column.first().copied().unwrap_or(0.0);
    let n = column.len().max(1) as f64;
    let (peak, square) = column.iter().fold((0.0_f64, 0.0), |(p, s), v| {
        let d = (v - start).to_degrees();
        (p.max(d.abs()), s + d * d)
    });
    Ok((peak, (square / n).sqrt()))
}

pub fn metrics(trajectory: &Trajectory) -> Result<FieldMetrics, String> {
    let (peak_joint_pitch, _) = about_start(trajectory, "joint.pitch")?;
    let (_, rms_rear_pitch) = about_start(trajectory, "rearFrame.pitch")?;
    let (_, rms_rear_roll) = about_start(trajectory, "rearFrame.roll")?;
    let max_ltr = trajectory
        .require("stability.lateralLoadTransfer")?
        .iter()
        .fold(0.0_f64, |m, v| m.max(v.abs()));
    Ok(FieldMetrics {
        seat_av: last(trajectory, "comfort.seat.av")?,
        seat_awz: last(trajectory, "comfort.seat.awz")?,
        seat_vdvz: last(trajectory, "comfort.seat.vdvz")?,
        front_awz: last(trajectory, "comfort.frontFrame.awz")?,
        rear_awz: last(trajectory, "comfort.rearFrame.awz")?,
        peak_joint_pitch,
        rms_rear_pitch,
        rms_rear_roll,
        max_ltr,
        margin: 1.0 - max_ltr,
    })
}

/// One finished field run.
pub struct FieldResult {
    pub run: FieldRun,
    pub trajectory: Trajectory,
    pub metrics: FieldMetrics,
}

fn run_one(fmu: &Fmu, run: &FieldRun) -> Result<FieldResult, String> {
    let id = run.id.clone();
    let hooks = Hooks {
        log: Box::new(move |m| eprintln!("{id}: {m}")),
        progress: None,
        controller: if run.closed_loop {
            Some(leveling::with_preview()?)
        } else {
            None
        },
    };
    let experiment = Experiment {
        start_time: 0.0,
        stop_time: run.stop_time,
        output_interval: STEP,
        start_values: run.start_values.clone(),
        outputs: Vec::new(),
    };
    let trajectory =
        simulate::run(fmu, &experiment, hooks).map_err(|e| format!("field run {}: {e}", run.id))?;
    let metrics = metrics(&trajectory).map_err(|e| format!("field run {}: {e}", run.id))?;
    Ok(FieldResult {
        run: run.clone(),
        trajectory,
        metrics,
    })
}

/// Runs every field run on `threads` threads (report order kept).
pub fn run_all(fmu: &Fmu, threads: usize) -> Result<Vec<FieldResult>, String> {
    let runs = runs(&fmu.dir.join("resources"));
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<FieldResult, String>>>> =
        Mutex::new((0..runs.len()).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..threads.clamp(1, runs.len()) {
            scope.spawn(|| loop {
                let index = next.fetch_add(1, Ordering::Relaxed);
                let Some(run) = runs.get(index) else {
                    break;
                };
                let result = run_one(fmu, run);
                if let Ok(mut results) = results.lock() {
                    if let Some(slot) = results.get_mut(index) {
                        *slot = Some(result);
                    }
                }
            });
        }
    });
    results
        .into_inner()
        .map_err(|_| "a field-run thread panicked".to_owned())?
        .into_iter()
        .zip(&runs)
        .map(|(r, run)| r.unwrap_or_else(|| Err(format!("field run {} did not run", run.id))))
        .collect()
}

/// The locked and the closed-loop result of one study.
fn pair(results: &[FieldResult], study: Study) -> Option<(&FieldResult, &FieldResult)> {
    let find = |closed| {
        results
            .iter()
            .find(|r| r.run.study == study && r.run.closed_loop == closed)
    };
    Some((find(false)?, find(true)?))
}

/// Bars of width 0.36 centred at each x: outlined rectangles, 3 px, joined along y = 0 (plot.rs
/// draws lines only).
fn bar(label: &str, color: plotters::style::RGBColor, bars: &[(f64, f64)]) -> Series {
    let mut points = Vec::new();
    for &(x, height) in bars {
        let (left, right) = (x - 0.18, x + 0.18);
        points.extend([
            (left, 0.0),
            (left, height),
            (right, height),
            (right, 0.0),
            (left, 0.0),
        ]);
    }
    Series {
        label: label.to_owned(),
        color,
        width: 3,
        points,
    }
}

fn grouped(title: &str, y_label: &str, values: &[(f64, f64)]) -> Panel {
    let locked: Vec<(f64, f64)> = values
        .iter()
        .enumerate()
        .map(|(i, v)| (i as f64 + 1.0 - 0.2, v.0))
        .collect();
    let closed: Vec<(f64, f64)> = values
        .iter()
        .enumerate()
        .map(|(i, v)| (i as f64 + 1.0 + 0.2, v.1))
        .collect();
    let top = values.iter().fold(0.0_f64, |m, v| m.max(v.0).max(v.1));
    Panel {
        title: title.to_owned(),
        x_label: "quantity (numbered as in the title)".to_owned(),
        y_label: y_label.to_owned(),
        series: vec![
            bar("legs locked", PALETTE[0], &locked),
            bar("closed loop, scanner preview", PALETTE[2], &closed),
        ],
        x_range: Some((0.4, values.len() as f64 + 0.6)),
        y_range: Some((0.0, 1.25 * top.max(1e-9))),
        ..Panel::default()
    }
}

/// Writes the figures; returns their paths.
pub fn figures(out: &Path, results: &[FieldResult]) -> Result<Vec<PathBuf>, String> {
    let mut written = Vec::new();
    for (class, _) in ROUGH_CLASSES {
        let Some((locked, closed)) = pair(results, Study::Rough(class)) else {
            continue;
        };
        let (a, b) = (&locked.metrics, &closed.metrics);
        let figure = Figure {
            title: format!(
                "ISO 8608 class {class} (seed {ROUGH_SEED}), {ROUGH_SPEED} m/s, {ROUGH_STOP} s: legs locked vs closed loop"
            ),
            panels: vec![
                grouped(
                    "ISO 2631-1: 1 seat a_v, 2 seat a_wz, 3 seat VDV_z, 4 front a_wz, 5 rear a_wz",
                    "m/s² (VDV: m/s^1.75)",
                    &[
                        (a.seat_av, b.seat_av),
                        (a.seat_awz, b.seat_awz),
                        (a.seat_vdvz, b.seat_vdvz),
                        (a.front_awz, b.front_awz),
                        (a.rear_awz, b.rear_awz),
                    ],
                ),
                grouped(
                    "Attitude: 1 peak joint pitch, 2 r.m.s. rear pitch, 3 r.m.s. rear roll",
                    "deg",
                    &[
                        (a.peak_joint_pitch, b.peak_joint_pitch),
                        (a.rms_rear_pitch, b.rms_rear_pitch),
                        (a.rms_rear_roll, b.rms_rear_roll),
                    ],
                ),
            ],
            columns: 2,
            size: (1500, 620),
        };
        let path = out.join(format!("field_rough_{class}.png"));
        plot::draw(&figure, &path)?;
        written.push(path);
    }
    let mut panels = Vec::new();
    for (column, y_label, degrees) in [
        ("rearFrame.roll", "rear-frame roll (deg)", true),
        (
            "stability.lateralLoadTransfer",
            "lateral load transfer (1)",
            false,
        ),
    ] {
        for slope in SIDE_SLOPES {
            let Some((locked, closed)) = pair(results, Study::SideSlope(slope)) else {
                continue;
            };
            let series = [
                (locked, "legs locked", PALETTE[0]),
                (closed, "closed loop, scanner preview", PALETTE[2]),
            ]
            .iter()
            .map(|(r, label, color)| {
                let time = r.trajectory.time();
                let values = r.trajectory.require(column)?;
                Ok(Series {
                    label: format!("{label} (margin 1 − max|LTR| = {:.3})", r.metrics.margin),
                    color: *color,
                    width: 2,
                    points: time
                        .iter()
                        .zip(values)
                        .map(|(t, v)| (*t, if degrees { v.to_degrees() } else { *v }))
                        .collect(),
                })
            })
            .collect::<Result<Vec<_>, String>>()?;
            panels.push(Panel {
                title: format!("{slope}° cross slope, obstacle under the uphill (left) wheels"),
                x_label: "time (s)".to_owned(),
                y_label: y_label.to_owned(),
                series,
                ..Panel::default()
            });
        }
    }
    if !panels.is_empty() {
        let figure = Figure {
            title: format!(
                "Side slope at {SIDE_SPEED} m/s (μ = 0.8, C_α = 20 000 N/rad): legs locked vs closed loop"
            ),
            panels,
            columns: 2,
            size: (1500, 1000),
        };
        let path = out.join("field_side_slope.png");
        plot::draw(&figure, &path)?;
        written.push(path);
    }
    if let Some((locked, closed)) = pair(results, Study::Patch) {
        let mut panels = Vec::new();
        for (column, y_label) in [
            ("joint.pitch", "joint pitch − its start (deg)"),
            ("rearFrame.pitch", "rear-frame pitch − its start (deg)"),
        ] {
            let series = [
                (locked, "legs locked", PALETTE[0]),
                (closed, "closed loop, scanner preview", PALETTE[2]),
            ]
            .iter()
            .map(|(r, label, color)| {
                let values = r.trajectory.require(column)?;
                let start = values.first().copied().unwrap_or(0.0);
                Ok(Series {
                    label: (*label).to_owned(),
                    color: *color,
                    width: 2,
                    points: r
                        .trajectory
                        .time()
                        .iter()
                        .zip(values)
                        .map(|(t, v)| (*t, (v - start).to_degrees()))
                        .collect(),
                })
            })
            .collect::<Result<Vec<_>, String>>()?;
            panels.push(Panel {
                title: format!("{PATCH} (the paper's obstacle as a grid), {PATCH_SPEED} m/s"),
                x_label: "time (s)".to_owned(),
                y_label: y_label.to_owned(),
                series,
                ..Panel::default()
            });
        }
        let figure = Figure {
            title: "Measured patch: legs locked vs closed loop".to_owned(),
            panels,
            columns: 2,
            size: (1500, 560),
        };
        let path = out.join("field_patch.png");
        plot::draw(&figure, &path)?;
        written.push(path);
    }
    Ok(written)
}

/// Writes one CSV per field run; returns their paths.
pub fn write_csvs(out: &Path, results: &[FieldResult]) -> Result<Vec<PathBuf>, String> {
    results
        .iter()
        .map(|r| {
            let path = out.join(format!("{}.csv", r.run.id));
            csv::write(&path, &r.trajectory)?;
            Ok(path)
        })
        .collect()
}

/// −x % (a cut) or +x % (worse) of `closed` against `locked`.
fn change(locked: f64, closed: f64) -> String {
    if locked == 0.0 {
        return "—".to_owned();
    }
    let r = 100.0 * (closed / locked - 1.0);
    if r <= 0.0 {
        format!("−{:.0} %", -r)
    } else {
        format!("+{r:.0} %")
    }
}

/// The REPORT.md sections of the field studies.
pub fn markdown(results: &[FieldResult]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "\n## Field studies (issue 18): rough ground and side slope\n"
    );
    let _ = writeln!(
        out,
        "Every run goes through the FMUs: ForestryChassis alone with the legs locked \
         (`legs.mode` = 0), or closed with LevelingController.fmu whose terrain preview reads the \
         chassis' 32 scanner heights (`preview.source` = scanner; `tools/src/field.rs`). CSVs \
         `rough*.csv`, `sideSlope*.csv` beside this report.\n"
    );
    let _ = writeln!(out, "### Rough ground (ISO 8608 classes C, D, E)\n");
    let _ = writeln!(
        out,
        "{ROUGH_SPEED} m/s for {ROUGH_STOP} s over `terrain.roughness.class` C, D, E, seed {ROUGH_SEED} \
         (the same random phases in every class, so that only the PSD level differs). ISO 8608 classes the ground by its displacement PSD G_d(n0) at n0 = 0.1 cycle/m (C: 256, \
         D: 1024, E: 4096·10⁻⁶ m³, each class 4× the one before, 6 dB). The comfort values are \
         ISO 2631-1's at the end of the run: a_w (Wk vertical, Wd horizontal, §6.4), a_v the \
         vibration total value (§7.2.3, k = 1.4, 1.4, 1), VDV (§6.3.2); the frames' a_wz at \
         their barycentres.\n"
    );
    let _ = writeln!(
        out,
        "| class | legs | seat a_v (m/s²) | seat a_wz (m/s²) | seat VDV_z (m/s^1.75) | front a_wz | rear a_wz | peak joint pitch (°) | r.m.s. rear pitch (°) | r.m.s. rear roll (°) |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|---|");
    for (class, _) in ROUGH_CLASSES {
        let Some((locked, closed)) = pair(results, Study::Rough(class)) else {
            let _ = writeln!(out, "| {class} | (not run) | | | | | | | | |");
            continue;
        };
        for (r, what) in [(locked, "locked"), (closed, "closed loop")] {
            let m = &r.metrics;
            let _ = writeln!(
                out,
                "| {class} | {what} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.2} | {:.3} | {:.3} |",
                m.seat_av, m.seat_awz, m.seat_vdvz, m.front_awz, m.rear_awz, m.peak_joint_pitch, m.rms_rear_pitch, m.rms_rear_roll
            );
        }
        let (a, b) = (&locked.metrics, &closed.metrics);
        let _ = writeln!(
            out,
            "| {class} | change | {} | {} | {} | {} | {} | {} | {} | {} |",
            change(a.seat_av, b.seat_av),
            change(a.seat_awz, b.seat_awz),
            change(a.seat_vdvz, b.seat_vdvz),
            change(a.front_awz, b.front_awz),
            change(a.rear_awz, b.rear_awz),
            change(a.peak_joint_pitch, b.peak_joint_pitch),
            change(a.rms_rear_pitch, b.rms_rear_pitch),
            change(a.rms_rear_roll, b.rms_rear_roll)
        );
    }
    let _ = writeln!(
        out,
        "\nFigures: `field_rough_C.png`, `field_rough_D.png`, `field_rough_E.png` (one bar chart per class).\n"
    );
    let _ = writeln!(out, "{}", rough_reading(results));
    let _ = writeln!(out, "### Side slope\n");
    let _ = writeln!(
        out,
        "{SIDE_SPEED} m/s on a cross slope rising to the left, the paper's 100 mm obstacle under the \
         uphill (left) wheels only (`obstacle.fullWidth` = false), tyres for slope work \
         (`tyre.friction` = 0.8, `tyre.corneringStiffness` = 20 000 N/rad; the paper's tyre \
         slides sideways from 16.6°). LTR = (ΣN_left − ΣN_right)/ΣN; ±1 is a wheel side lifting \
         off, so 1 − max|LTR| is the margin left to tip-up.\n"
    );
    let _ = writeln!(
        out,
        "| cross slope | legs | max \\|LTR\\| | margin 1 − max \\|LTR\\| | r.m.s. rear roll (°) | peak joint pitch (°) | seat a_v (m/s²) |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|");
    for slope in SIDE_SLOPES {
        let Some((locked, closed)) = pair(results, Study::SideSlope(slope)) else {
            continue;
        };
        for (r, what) in [(locked, "locked"), (closed, "closed loop")] {
            let m = &r.metrics;
            let _ = writeln!(
                out,
                "| {slope}° | {what} | {:.3} | {:.3} | {:.3} | {:.2} | {:.3} |",
                m.max_ltr, m.margin, m.rms_rear_roll, m.peak_joint_pitch, m.seat_av
            );
        }
    }
    let _ = writeln!(
        out,
        "\nFigure: `field_side_slope.png` (roll and LTR over time).\n"
    );
    let _ = writeln!(out, "{}", side_reading(results));
    let _ = writeln!(out, "### Measured patch\n");
    let _ = writeln!(
        out,
        "`terrain.file` = `{PATCH}` from the chassis FMU's resources (the paper's 100 mm obstacle \
         written as an ESRI ASCII grid, 2 mm cells; built-in obstacle removed, \
         `tyre.contactRule` = voronoi, with which the grid gives P1's peak within 0.011°), \
         {PATCH_SPEED} m/s, 15 s. The closed loop sees it only through the scanner: the \
         obstacle-parameter preview would know nothing of a grid. Figure: `field_patch.png`.\n"
    );
    let _ = writeln!(
        out,
        "| legs | peak joint pitch (°) | r.m.s. rear pitch (°) | seat a_v (m/s²) | seat a_wz (m/s²) | seat VDV_z |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|");
    if let Some((locked, closed)) = pair(results, Study::Patch) {
        for (r, what) in [(locked, "locked"), (closed, "closed loop")] {
            let m = &r.metrics;
            let _ = writeln!(
                out,
                "| {what} | {:.2} | {:.3} | {:.3} | {:.3} | {:.3} |",
                m.peak_joint_pitch, m.rms_rear_pitch, m.seat_av, m.seat_awz, m.seat_vdvz
            );
        }
        let (a, b) = (&locked.metrics, &closed.metrics);
        let _ = writeln!(
            out,
            "\n**Reading.** On the measured grid the scanner preview cuts the peak joint pitch by \
             {:.1} % against locked legs (the built-in obstacle's P1: see P1cp above), so the \
             closed loop needs no terrain parameters; the seat's a_wz changes by {}.\n",
            cut(a.peak_joint_pitch, b.peak_joint_pitch),
            change(a.seat_awz, b.seat_awz)
        );
    }
    out
}

/// The cut (+) or growth (−) in per cent of `closed` against `locked`.
fn cut(locked: f64, closed: f64) -> f64 {
    if locked == 0.0 {
        0.0
    } else {
        100.0 * (1.0 - closed / locked)
    }
}

/// What the rough-ground numbers say, with the measured ranges.
fn rough_reading(results: &[FieldResult]) -> String {
    let pairs: Vec<_> = ROUGH_CLASSES
        .iter()
        .filter_map(|(class, _)| pair(results, Study::Rough(class)))
        .collect();
    let span = |f: fn(&FieldMetrics) -> f64| {
        pairs
            .iter()
            .map(|(a, b)| cut(f(&a.metrics), f(&b.metrics)))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), c| {
                (lo.min(c), hi.max(c))
            })
    };
    let pitch = span(|m| m.rms_rear_pitch);
    let roll = span(|m| m.rms_rear_roll);
    let joint = span(|m| m.peak_joint_pitch);
    let awz = span(|m| m.seat_awz);
    let vdv = span(|m| m.seat_vdvz);
    format!(
        "**Reading.** The legs do what the controller asks of them, keep the rear frame level: its \
         r.m.s. pitch falls by {:.0}–{:.0} % and its roll by {:.0}–{:.0} %, and the peak joint \
         pitch by {:.0}–{:.0} %, over every class. They do not improve the ride in ISO 2631-1's \
         sense: the seat's a_wz grows by {:.0}–{:.0} % and VDV_z by {:.0}–{:.0} % (a negative \
         growth would be a cut). The reason is the control law's band: it is an attitude loop \
         (gains 6–8 1/s, 3 Hz measurement filter, 0.2 m/s rods) that moves the frames bodily to \
         keep them level, and at 1 m/s the ISO 8608 band of 0.05–2 cycle/m is 0.05–2 Hz, where the \
         loop follows (its joint-pitch crossover is about 1.1 Hz, docs/controller.md), so the legs add heave and pitch accelerations that Wk still weights (it \
         falls by only 6 dB from its 4–8 Hz plateau to 1 Hz, ISO 2631-1 Table 3); nothing in the \
         loop isolates the 5–7 Hz bounce modes on the tyres, which a suspension would have to do. The \
         paper's claim of better ride comfort (from barycentre accelerations on one block) \
         therefore holds on the forest floor for the attitude (a levelled load and operator) and \
         not for the whole-body vibration dose; a comfort-oriented controller (a skyhook term, \
         `heave.velocityGain`) is an open question.\n",
        pitch.0,
        pitch.1,
        roll.0,
        roll.1,
        joint.0,
        joint.1,
        -awz.1,
        -awz.0,
        -vdv.1,
        -vdv.0,
    )
}

/// What the side-slope numbers say.
/// Largest |rear-frame roll − its start| (deg) from `from` s on.
fn roll_rise_after(result: &FieldResult, from: f64) -> f64 {
    let (time, roll) = (
        result.trajectory.time(),
        result.trajectory.column("rearFrame.roll"),
    );
    let Some(roll) = roll else { return f64::NAN };
    let start = roll.first().copied().unwrap_or(0.0);
    time.iter()
        .zip(roll)
        .filter(|(t, _)| **t >= from)
        .fold(0.0_f64, |m, (_, r)| m.max((r - start).to_degrees().abs()))
}

fn side_reading(results: &[FieldResult]) -> String {
    let mut text = String::from(
        "**Reading.** On the slope the legs level the rear frame over the obstacle while its own \
         wheels cross it (from 6.5 s on), the largest rear-frame roll away from the slope's being ",
    );
    for slope in SIDE_SLOPES {
        if let Some((a, b)) = pair(results, Study::SideSlope(slope)) {
            let _ = write!(
                text,
                "{:.2}° with the legs locked and {:.2}° closed loop at {slope}°; ",
                roll_rise_after(a, 6.5),
                roll_rise_after(b, 6.5)
            );
        }
    }
    let mut text = text.trim_end_matches("; ").to_owned();
    text.push_str(
        ". While the front wheels cross (3.8–5.5 s) the closed loop rolls the rear frame more than \
         the locked legs: the \
         preview (MODEL.md §7.4 c) raises each rear wheel with the front wheel on its side, so the \
         left legs extend as the front-left wheel climbs. The load transfer is dominated by short \
         spikes as single tyres strike the obstacle's edges (the front frame's wheels have no \
         legs), so the margin 1 − max|LTR| changes little: ",
    );
    for slope in SIDE_SLOPES {
        if let Some((a, b)) = pair(results, Study::SideSlope(slope)) {
            let _ = write!(
                text,
                "{slope}°: {:.3} locked, {:.3} closed loop; ",
                a.metrics.margin, b.metrics.margin
            );
        }
    }
    text.push_str(
        "far from tip-up either way (the rigid vehicle tips at 51.1°, docs/chassis-model.md).\n",
    );
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_study_has_a_locked_and_a_closed_loop_run_with_distinct_ids() {
        let runs = runs(Path::new("/resources"));
        assert_eq!(
            runs.len(),
            2 * (ROUGH_CLASSES.len() + SIDE_SLOPES.len() + 1)
        );
        let mut ids: Vec<&str> = runs.iter().map(|r| r.id.as_str()).collect();
        ids.sort_unstable();
        ids.dedup();
        assert_eq!(ids.len(), runs.len());
        for run in &runs {
            let mode = run
                .start_values
                .iter()
                .find(|(n, _)| n == "legs.mode")
                .map(|(_, v)| v.clone());
            assert_eq!(mode, Some(StartValue::Integer(i32::from(run.closed_loop))));
        }
    }

    #[test]
    fn the_metrics_are_read_from_the_columns() {
        let trajectory = Trajectory {
            names: [
                "time",
                "joint.pitch",
                "rearFrame.pitch",
                "rearFrame.roll",
                "stability.lateralLoadTransfer",
                "comfort.seat.av",
                "comfort.seat.awz",
                "comfort.seat.vdvz",
                "comfort.frontFrame.awz",
                "comfort.rearFrame.awz",
            ]
            .map(str::to_owned)
            .to_vec(),
            kinds: vec![simulate::ColumnKind::Real; 10],
            columns: vec![
                vec![0.0, 1.0],
                vec![0.1, 0.1 + 2f64.to_radians()],
                vec![0.0, 0.0],
                vec![0.0, 0.0],
                vec![-0.2, 0.5],
                vec![0.0, 1.5],
                vec![0.0, 1.0],
                vec![0.0, 2.0],
                vec![0.0, 0.7],
                vec![0.0, 0.6],
            ],
        };
        let Ok(m) = metrics(&trajectory) else {
            panic!("metrics")
        };
        assert!((m.peak_joint_pitch - 2.0).abs() < 1e-12);
        assert_eq!((m.max_ltr, m.margin), (0.5, 0.5));
        assert_eq!((m.seat_av, m.seat_vdvz, m.rear_awz), (1.5, 2.0, 0.6));
    }
}

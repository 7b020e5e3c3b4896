//! REPORT.md of `tools reproduce`: per run, the FMU's numbers beside MODEL.md §11 (the Python
//! prototype) and the paper (MODEL.md §8), then the comparison with the paper and the reasons
//! for every difference.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Duration;

use crate::metrics::Metrics;
use crate::reproduce::Run;
use crate::scenarios::{Legs, OUTPUT_INTERVAL};
use modeldescription::schema::VariableType;
use modeldescription::FmiModelDescription;

use crate::simulate::{Fmu, StartValue};
use fmu::model::chassis::substep_count;

/// One row of MODEL.md §11 (pitch-plane Python prototype, RK45 with 1 ms maximum step).
#[derive(Debug, Clone, Copy)]
pub struct Prototype {
    pub peak_joint_pitch: f64,
    pub front_rise: (f64, f64),
    pub rear_rise: (f64, f64),
    pub az_peak: (f64, f64),
    pub az_rms: (f64, f64),
    /// Front axle, rear frame's front axle, rear axle.
    pub wheel_off: (f64, f64, f64),
    pub crossed: bool,
    /// False where §11 itself says the row is not a valid reference.
    pub valid: bool,
}

/// §11's row for the run `id`, where it has one.
pub fn prototype(id: &str) -> Option<Prototype> {
    let row = |peak, front, rear, az_peak, az_rms, wheel_off| Prototype {
        peak_joint_pitch: peak,
        front_rise: front,
        rear_rise: rear,
        az_peak,
        az_rms,
        wheel_off,
        crossed: true,
        valid: true,
    };
    Some(match id {
        "P1" => row(
            12.99,
            (-11.0, 55.0),
            (-2.0, 64.0),
            (4.6, 5.0),
            (0.51, 0.51),
            (0.0, 0.0, 0.0),
        ),
        "P2" => row(
            17.52,
            (-86.0, 136.0),
            (-130.0, 189.0),
            (9.3, 11.7),
            (1.18, 1.89),
            (0.0, 0.32, 0.23),
        ),
        "P3" => row(
            7.15,
            (-33.0, 103.0),
            (-33.0, 104.0),
            (4.6, 7.6),
            (0.75, 1.07),
            (0.0, 0.0, 0.0),
        ),
        "P4" => row(
            1.85,
            (-6.0, 101.0),
            (-7.0, 101.0),
            (7.4, 9.6),
            (0.76, 0.91),
            (0.0, 0.0, 0.0),
        ),
        "H1" => row(
            19.56,
            (-16.0, 81.0),
            (-1.0, 94.0),
            (3.8, 5.6),
            (0.50, 0.50),
            (0.0, 0.0, 0.0),
        ),
        // §11's 150 mm "wheel" row: it matches the time clock (H2t), not H2's distance clock.
        "H2t" => row(
            19.57,
            (-31.0, 128.0),
            (-76.0, 104.0),
            (4.1, 6.3),
            (0.74, 1.02),
            (0.0, 0.0, 0.0),
        ),
        "H3" => row(
            2.52,
            (-9.0, 151.0),
            (-11.0, 151.0),
            (7.5, 9.8),
            (0.76, 0.94),
            (0.0, 0.0, 0.0),
        ),
        "V1" => row(
            27.95,
            (-18.0, 155.0),
            (-18.0, 97.0),
            (44.8, 32.7),
            (3.51, 2.80),
            (0.75, 0.87, 0.59),
        ),
        "V2" => Prototype {
            valid: false,
            ..row(
                35.27,
                (-69.0, 155.0),
                (-91.0, 190.0),
                (44.7, 36.1),
                (4.76, 4.82),
                (0.76, 2.38, 1.68),
            )
        },
        "V3" => row(
            8.22,
            (-19.0, 208.0),
            (-25.0, 202.0),
            (42.1, 42.2),
            (4.11, 4.22),
            (0.79, 0.91, 0.82),
        ),
        _ => return None,
    })
}

/// The paper's numbers (MODEL.md §8): Fig. 7 maxima and the crossing windows of Fig. 6.
pub const PAPER_PEAK_FC3DOF: f64 = 37.0;
pub const PAPER_PEAK_LW: f64 = 4.0;
pub const PAPER_REDUCTION_PERCENT: f64 = 89.1;
pub const PAPER_FRONT_CROSSING: (f64, f64) = (3.8, 5.3);
pub const PAPER_REAR_CROSSING: (f64, f64) = (7.5, 11.5);

pub struct Context<'a> {
    pub fmu: &'a Fmu,
    pub runs: &'a [Run],
    pub figures: &'a [PathBuf],
    pub wall_time: Duration,
}

fn range(r: (f64, f64)) -> String {
    format!("{:.0} .. {:.0}", r.0, r.1)
}

fn window(w: Option<(f64, f64)>) -> String {
    w.map_or_else(
        || "not reached".to_owned(),
        |(a, b)| format!("{a:.2} – {b:.2}"),
    )
}

fn yes_no(b: bool) -> &'static str {
    if b {
        "yes"
    } else {
        "**no**"
    }
}

fn wheel_off(m: &Metrics) -> String {
    let w = m.wheel_off;
    format!(
        "{:.2}/{:.2} · {:.2}/{:.2} · {:.2}/{:.2}",
        w[0], w[1], w[2], w[3], w[4], w[5]
    )
}

/// Whether the paper's 100 mm results apply to this run (the 150 mm text is missing).
fn paper_applies(run: &Run) -> bool {
    (run.scenario.obstacle_height - 0.1).abs() < 1e-9
}

fn summary_table(out: &mut String, runs: &[Run]) {
    out.push_str(
        "| run | v (m/s) | h (mm) | legs | peak ψ (deg) | §11 | Δz front (mm) | Δz rear (mm) | peak a_z F / R (m/s²) | RMS a_z F / R | wheel-off (s) F · RF · RR (left/right) | crossed |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for run in runs {
        let m = &run.metrics;
        let reference = prototype(run.scenario.id).map_or_else(
            || "—".to_owned(),
            |p| {
                format!(
                    "{:.2}{}",
                    p.peak_joint_pitch,
                    if p.valid { "" } else { " (†)" }
                )
            },
        );
        let _ = writeln!(
            out,
            "| {} | {} | {:.0} | {} | **{:.2}** | {} | {} | {} | {:.1} / {:.1} | {:.2} / {:.2} | {} | {} |",
            run.scenario.id,
            run.scenario.speed,
            run.scenario.obstacle_height * 1000.0,
            run.scenario.title,
            m.peak_joint_pitch,
            reference,
            range(m.front_rise),
            range(m.rear_rise),
            m.front_az_peak,
            m.rear_az_peak,
            m.front_az_rms,
            m.rear_az_rms,
            wheel_off(m),
            yes_no(m.crossed),
        );
    }
}

fn run_table(out: &mut String, run: &Run) {
    let m = &run.metrics;
    let s = &run.scenario;
    let p = prototype(s.id);
    let paper = paper_applies(run);
    let _ = writeln!(
        out,
        "\n### {} — {} ({} m/s, {:.0} mm)\n",
        s.id,
        s.title,
        s.speed,
        s.obstacle_height * 1000.0
    );
    let settings: Vec<String> = s
        .start_values
        .iter()
        .map(|(n, v)| format!("`{n}={v}`"))
        .collect();
    let _ = writeln!(
        out,
        "Start values: {}. CSV: [`{}.csv`]({}.csv). Wall time {:.2} s.\n",
        settings.join(" "),
        s.id,
        s.id,
        run.wall_time.as_secs_f64()
    );
    out.push_str("| quantity | this FMU | MODEL.md §11 prototype | paper (MODEL.md §8) |\n|---|---|---|---|\n");
    let proto = |f: &dyn Fn(&Prototype) -> String| {
        p.map_or_else(
            || "—".to_owned(),
            |p| {
                let text = f(&p);
                if p.valid {
                    text
                } else {
                    format!("{text} (†)")
                }
            },
        )
    };
    let locked = s.legs == Legs::Locked;
    let paper_peak = match (paper, locked) {
        (false, _) => "150 mm result text missing".to_owned(),
        (true, true) => format!("≈ {PAPER_PEAK_FC3DOF}° (FC-3DOF)"),
        (true, false) => format!("≈ {PAPER_PEAK_LW}° (FC-3DOF&LW)"),
    };
    let rows: [(String, String, String, String); 10] = [
        (
            "peak joint pitch max abs(ψ − ψ(0)) (deg)".into(),
            format!(
                "**{:.2}** (at t = {:.2} s)",
                m.peak_joint_pitch, m.peak_joint_pitch_time
            ),
            if s.id == "H2" {
                "— (§11's 150 mm \"wheel\" row is the setting of H2t)".to_owned()
            } else {
                proto(&|p| format!("{:.2}", p.peak_joint_pitch))
            },
            paper_peak,
        ),
        (
            "ψ − ψ(0) min .. max (deg); ψ(0)".into(),
            format!(
                "{:.2} .. {:.2}; {:.3}",
                m.joint_pitch_range.0, m.joint_pitch_range.1, m.initial_joint_pitch
            ),
            "—".into(),
            "—".into(),
        ),
        (
            "front barycentre z − z(0) (mm)".into(),
            range(m.front_rise),
            proto(&|p| range(p.front_rise)),
            "curves only (Fig. 6)".into(),
        ),
        (
            "rear barycentre z − z(0) (mm)".into(),
            range(m.rear_rise),
            proto(&|p| range(p.rear_rise)),
            "curves only (Fig. 6)".into(),
        ),
        (
            "peak abs(a_z) front / rear (m/s²)".into(),
            format!("{:.1} / {:.1}", m.front_az_peak, m.rear_az_peak),
            proto(&|p| format!("{:.1} / {:.1}", p.az_peak.0, p.az_peak.1)),
            "curves only (Fig. 9)".into(),
        ),
        (
            "RMS a_z front / rear (m/s²)".into(),
            format!("{:.2} / {:.2}", m.front_az_rms, m.rear_az_rms),
            proto(&|p| format!("{:.2} / {:.2}", p.az_rms.0, p.az_rms.1)),
            "—".into(),
        ),
        (
            "wheel-off time (s): front · rear-frame front · rear-frame rear axle (left/right)"
                .into(),
            wheel_off(m),
            proto(&|p| {
                format!(
                    "{:.2} · {:.2} · {:.2} (per axle)",
                    p.wheel_off.0, p.wheel_off.1, p.wheel_off.2
                )
            }),
            "—".into(),
        ),
        (
            "front axle on the obstacle (s)".into(),
            window(m.front_crossing),
            "—".into(),
            if paper {
                format!("{} – {}", PAPER_FRONT_CROSSING.0, PAPER_FRONT_CROSSING.1)
            } else {
                "—".into()
            },
        ),
        (
            "rear-frame axles on the obstacle (s)".into(),
            window(m.rear_crossing),
            "—".into(),
            if paper {
                format!("{} – {}", PAPER_REAR_CROSSING.0, PAPER_REAR_CROSSING.1)
            } else {
                "—".into()
            },
        ),
        (
            "crossed (mean speed)".into(),
            format!("{} ({:.3} m/s)", yes_no(m.crossed), m.mean_speed),
            proto(&|p| yes_no(p.crossed).to_owned()),
            if paper {
                "yes, in ≈ 12.5 s".into()
            } else {
                "—".into()
            },
        ),
    ];
    for (quantity, ours, reference, paper) in rows {
        let _ = writeln!(out, "| {quantity} | {ours} | {reference} | {paper} |");
    }
    if !run.messages.is_empty() {
        let _ = writeln!(
            out,
            "\nThe FMU logged {} message(s) during this run:\n",
            run.messages.len()
        );
        for message in run.messages.iter().take(12) {
            let _ = writeln!(out, "- {}", message.text);
        }
        if run.messages.len() > 12 {
            let _ = writeln!(out, "- … ({} more)", run.messages.len() - 12);
        }
    }
}

fn find<'a>(runs: &'a [Run], id: &str) -> Option<&'a Run> {
    runs.iter().find(|r| r.scenario.id == id)
}

fn reduction(runs: &[Run], base: &str, with: &str) -> Option<(f64, f64, f64)> {
    let a = find(runs, base)?.metrics.peak_joint_pitch;
    let b = find(runs, with)?.metrics.peak_joint_pitch;
    Some((a, b, 100.0 * (a - b) / a))
}

fn paper_comparison(out: &mut String, runs: &[Run]) {
    out.push_str("\n## The paper's headline numbers\n\n");
    out.push_str(
        "Fig. 7 of the paper gives a maximum joint pitch of ≈ 37° without legs (FC-3DOF) and ≈ 4° with them \
         (FC-3DOF&LW), a decrease of 89.1 % ((Max1 − Max2)/Max1; (37 − 4)/37 is 89.2 %, so Max2 was about 4.03°). \
         The same ratio from these runs:\n\n\
         | comparison | FC-3DOF peak (deg) | FC-3DOF&LW peak (deg) | decrease | paper |\n|---|---|---|---|---|\n",
    );
    let pairs = [
        ("P1", "P3", "100 mm, 0.42 m/s, schedule as wheel speed"),
        ("P1", "P4", "100 mm, 0.42 m/s, ideal terrain following"),
        (
            "P1",
            "P2",
            "100 mm, 0.42 m/s, schedule as rod speed (literal)",
        ),
        ("H1", "H2", "150 mm, 0.42 m/s, schedule as wheel speed"),
        ("H1", "H3", "150 mm, 0.42 m/s, ideal terrain following"),
        (
            "H1",
            "H2t",
            "150 mm, 0.42 m/s, schedule as wheel speed, time clock",
        ),
        ("V1", "V2", "100 mm, 2 m/s, schedule as wheel speed"),
        ("V1", "V3", "100 mm, 2 m/s, ideal terrain following"),
    ];
    for (base, with, what) in pairs {
        if let Some((a, b, r)) = reduction(runs, base, with) {
            let paper = if what.starts_with("100 mm") {
                format!("{PAPER_PEAK_FC3DOF} → {PAPER_PEAK_LW}: −{PAPER_REDUCTION_PERCENT} %")
            } else {
                "not in the available text".to_owned()
            };
            let _ = writeln!(
                out,
                "| {base} → {with} ({what}) | {a:.2} | {b:.2} | {} | {paper} |",
                if r.abs() < 0.05 {
                    "none".to_owned()
                } else if r > 0.0 {
                    format!("−{r:.1} %")
                } else {
                    format!("+{:.1} % (worse)", -r)
                }
            );
        }
    }
    closed_loop_comparison(out, runs);
    if let Some(p1) = find(runs, "P1") {
        let _ = writeln!(
            out,
            "\nCrossing times at 0.42 m/s (P1, geometric windows, see the definitions below): front axle {} s \
             (paper 3.8 – 5.3 s), rear-frame axles {} s (paper 7.5 – 11.5 s).",
            window(p1.metrics.front_crossing),
            window(p1.metrics.rear_crossing)
        );
    }
    if let Some(v1) = find(runs, "V1") {
        let _ = writeln!(
            out,
            "At the paper's stated 2 m/s (V1) the same windows are {} s and {} s: the whole crossing takes about {:.1} s, \
             not the paper's 3.8 – 11.5 s.",
            window(v1.metrics.front_crossing),
            window(v1.metrics.rear_crossing),
            match (v1.metrics.front_crossing, v1.metrics.rear_crossing) {
                (Some((a, _)), Some((_, b))) => b - a,
                _ => f64::NAN,
            }
        );
    }
}

/// Issue 7: the closed loop with LevelingController.fmu against locked legs (not in the paper).
fn closed_loop_comparison(out: &mut String, runs: &[Run]) {
    let pairs = [
        (
            "P1",
            "P1c",
            "100 mm, 0.42 m/s, closed loop, no terrain preview",
            Some(70.0),
        ),
        (
            "P1",
            "P1cp",
            "100 mm, 0.42 m/s, closed loop, terrain preview from the chassis scanner",
            None,
        ),
        (
            "V1",
            "V1c",
            "100 mm, 2 m/s, closed loop, no terrain preview",
            None,
        ),
        (
            "V1",
            "V1cp",
            "100 mm, 2 m/s, closed loop, terrain preview from the chassis scanner",
            Some(40.0),
        ),
    ];
    for (base, with, what, goal) in pairs {
        if let Some((a, b, r)) = reduction(runs, base, with) {
            let change = if r >= 0.0 {
                format!("−{r:.1} %")
            } else {
                format!("+{:.1} % (worse)", -r)
            };
            let goal = goal.map_or_else(
                || "— (closed loop, not in the paper)".to_owned(),
                |g| {
                    format!(
                        "issue 7 goal ≥ {g:.0} %: {}",
                        if r >= g { "met" } else { "**missed**" }
                    )
                },
            );
            let _ = writeln!(
                out,
                "| {base} → {with} ({what}) | {a:.2} | {b:.2} | {change} | {goal} |"
            );
        }
    }
}

/// Every number further from §11 than the tolerance: 0.1° of pitch (the §11 reproduction
/// criterion of docs/chassis-model.md), 3 mm of excursion, 10 % (and 0.3 m/s²) of acceleration,
/// 0.05 s of wheel-off time.
fn prototype_deviations(out: &mut String, runs: &[Run]) {
    let mut flagged = Vec::new();
    for run in runs {
        let Some(p) = prototype(run.scenario.id).filter(|p| p.valid) else {
            continue;
        };
        let m = &run.metrics;
        let id = run.scenario.id;
        let mut check = |what: &str, ours: f64, theirs: f64, tolerance: f64, unit: &str| {
            if (ours - theirs).abs() > tolerance {
                flagged.push(format!("{id} {what} {ours:.2} {unit} (§11 {theirs:.2})"));
            }
        };
        check("peak ψ", m.peak_joint_pitch, p.peak_joint_pitch, 0.1, "°");
        check("front Δz min", m.front_rise.0, p.front_rise.0, 3.0, "mm");
        check("front Δz max", m.front_rise.1, p.front_rise.1, 3.0, "mm");
        check("rear Δz min", m.rear_rise.0, p.rear_rise.0, 3.0, "mm");
        check("rear Δz max", m.rear_rise.1, p.rear_rise.1, 3.0, "mm");
        let relative = |x: f64| (0.1 * x).max(0.3);
        check(
            "front peak a_z",
            m.front_az_peak,
            p.az_peak.0,
            relative(p.az_peak.0),
            "m/s²",
        );
        check(
            "rear peak a_z",
            m.rear_az_peak,
            p.az_peak.1,
            relative(p.az_peak.1),
            "m/s²",
        );
        check(
            "front RMS a_z",
            m.front_az_rms,
            p.az_rms.0,
            0.1 * p.az_rms.0,
            "m/s²",
        );
        check(
            "rear RMS a_z",
            m.rear_az_rms,
            p.az_rms.1,
            0.1 * p.az_rms.1,
            "m/s²",
        );
        let off = m.wheel_off;
        check(
            "front wheel-off",
            off[0].max(off[1]),
            p.wheel_off.0,
            0.05,
            "s",
        );
        check(
            "rear-frame front wheel-off",
            off[2].max(off[3]),
            p.wheel_off.1,
            0.05,
            "s",
        );
        check(
            "rear wheel-off",
            off[4].max(off[5]),
            p.wheel_off.2,
            0.05,
            "s",
        );
    }
    if flagged.is_empty() {
        out.push_str(
            "Every number is within tolerance of §11 where §11 has a valid row (0.1° of pitch, 3 mm, 10 % of \
             acceleration, 0.05 s of wheel-off time).\n",
        );
    } else {
        let _ = writeln!(
            out,
            "Numbers outside the tolerance of §11 (0.1° of pitch, 3 mm, 10 % and 0.3 m/s² of acceleration, \
             0.05 s of wheel-off time); the reasons are below:\n"
        );
        for item in flagged {
            let _ = writeln!(out, "- {item}");
        }
    }
}

/// `f(run)` for the run `id`, formatted, or "n/a" when that run is not in the list.
fn value(runs: &[Run], id: &str, f: impl Fn(&Metrics) -> String) -> String {
    find(runs, id).map_or_else(|| "n/a".to_owned(), |r| f(&r.metrics))
}

fn speed(value: Option<f64>) -> String {
    value.map_or_else(|| "n/a".to_owned(), |v| format!("{v:.2} m/s"))
}

fn degrees(runs: &[Run], id: &str) -> String {
    value(runs, id, |m| format!("{:.2}°", m.peak_joint_pitch))
}

/// The name of the chassis parameter whose description says how the FMU integrates.
const MAX_STEP: &str = "solver.maxStep";

/// How the FMU that ran integrated, in its own words: the description of `solver.maxStep` in its
/// model description (the chassis writes the integrator's description there, see
/// `forestry_chassis::MAX_STEP_DESCRIPTION`) and the maximum sub-step the runs used, against
/// their communication step. Read from the FMU, not written here, so it cannot go stale.
fn integration(description: &FmiModelDescription, runs: &[Run]) -> String {
    let scenario_values: Vec<StartValue> = runs
        .iter()
        .filter_map(|run| {
            run.scenario
                .start_values
                .iter()
                .find(|(name, _)| name == MAX_STEP)
                .map(|(_, value)| value.clone())
        })
        .collect();
    integration_sentence(description, &scenario_values)
}

/// [`integration`] for the values of `solver.maxStep` the scenarios set (none: its start value).
fn integration_sentence(description: &FmiModelDescription, set_by_runs: &[StartValue]) -> String {
    let variable = description
        .model_variables
        .variables
        .iter()
        .find(|v| v.name == MAX_STEP);
    let Some(description) = variable.and_then(|v| v.description.clone()) else {
        return format!(
            "(The FMU's model description has no {MAX_STEP} to say how it integrates.)"
        );
    };
    let default = variable.and_then(|v| match &v.ty {
        VariableType::Real(real) => real.start,
        _ => None,
    });
    let (prefix, suffix) = fmu::fmus::forestry_chassis::MAX_STEP_DESCRIPTION;
    let method = description
        .strip_prefix(prefix)
        .and_then(|d| d.strip_suffix(suffix))
        .map_or_else(
            || format!("what its model description says of `{MAX_STEP}`: \"{description}\""),
            str::to_owned,
        );
    let steps = match (default, set_by_runs.is_empty()) {
        (Some(max_step), true) => {
            let per_step = substep_count(OUTPUT_INTERVAL, max_step);
            format!(
                "`{MAX_STEP}` = {:.3} ms in every run (its default; no scenario sets it), so while nothing happens \
                 it takes {} sub-step{} per {:.1} ms communication step, more only where the error control \
                 or an event asks for them",
                max_step * 1e3,
                per_step,
                if per_step > 1 { "s" } else { "" },
                OUTPUT_INTERVAL * 1e3
            )
        }
        (_, false) => format!(
            "`{MAX_STEP}` as the scenarios set it ({} ms)",
            set_by_runs
                .iter()
                .map(|v| match v {
                    StartValue::Real(v) => format!("{:.3}", v * 1e3),
                    other => format!("{other:?}"),
                })
                .collect::<Vec<_>>()
                .join(", ")
        ),
        (None, true) => format!("`{MAX_STEP}` at a default the model description does not give"),
    };
    format!("The FMU integrates with {method}; {steps}.")
}

/// The reasons for every difference; the numbers quoted are those of this run.
fn reasons(fmu: &Fmu, runs: &[Run]) -> String {
    let integration = integration(&fmu.description, runs);
    // The geometry of the first reason, from the FMU's own defaults (no scenario changes them).
    let lever = fmu.start_of("frontAxle.x");
    let p1_height = find(runs, "P1").map(|run| run.scenario.obstacle_height);
    let step_tilt = match (lever, p1_height) {
        (Some(lever), Some(height)) => format!(
            "a {:.0} mm step under the front axle, {lever:.2} m ahead of the joint (`frontAxle.x`), tilts the \
             front frame by about atan({height}/{lever}) ≈ {:.0}°",
            height * 1e3,
            (height / lever).atan().to_degrees()
        ),
        _ => "a step under the front axle tilts the front frame by about its height over the axle's lever".to_owned(),
    };
    let lever_for_37 = p1_height.map_or_else(
        || "a far shorter lever".to_owned(),
        |height| {
            format!(
                "a lever of only about {:.2} m",
                height / 37f64.to_radians().tan()
            )
        },
    );
    let ramp = fmu.start_of("obstacle.rampAngle").map_or_else(
        || "obstacle's".to_owned(),
        |a| format!("{:.0}°", a.to_degrees()),
    );
    let friction = fmu
        .start_of("tyre.friction")
        .map_or_else(|| "n/a".to_owned(), |mu| format!("{mu}"));
    let p1_window =
        |which: fn(&Metrics) -> Option<(f64, f64)>| value(runs, "P1", |m| window(which(m)));
    let slowest = value(runs, "P1", |m| format!("{:.3} m/s", m.mean_speed));
    let p4_ratio =
        reduction(runs, "P1", "P4").map_or_else(|| "n/a".to_owned(), |r| format!("−{:.1} %", r.2));
    let p3_ratio =
        reduction(runs, "P1", "P3").map_or_else(|| "n/a".to_owned(), |r| format!("−{:.1} %", r.2));
    let v1_off = value(runs, "V1", |m| format!("{:.2} s", m.wheel_off[0]));
    let p2_rear_peak = value(runs, "P2", |m| format!("{:.1} m/s²", m.rear_az_peak));
    format!(
        r#"
## Why the numbers differ

### From the paper

* **The 37° of FC-3DOF is not reached (P1: {p1}).** At 0.42 m/s the crossing is nearly quasi-static, and
  then the joint angle is set by the geometry: {step_tilt}, and the largest fold comes when the rear frame's front axle
  climbs and lifts the joint while the front axle is back on flat ground (Fig. 7: P1's peak is at t = {p1_peak_time} s). A 37° fold would need
  {lever_for_37}, a far more violent crossing (at the stated 2 m/s, V1, the front wheels are
  airborne for {v1_off} and the peak grows to {v1}), or another angle (for example one containing roll or yaw).
  The paper's figures and most of its geometry (axle positions, joint height, masses and centres of mass, MODEL.md
  §5.2) are not available, so the model rests on the assumptions A4–A9 of MODEL.md §9: absolute angles depend on
  them and are indicative only.
* **With the legs the paper reports ≈ 4°; the schedule read as wheel speed gives {p3} ({p3_ratio}), the ideal
  legs {p4} ({p4_ratio}, against the paper's −89.1 %).** The paper's schedule is open loop: fixed rates during
  fixed intervals, written for its own (unknown) axle positions and speed. Read as wheel speed it moves each wheel
  100 mm down or 120 mm up at a constant rate, which does not follow the {ramp} ramps, so part of the fold remains.
  Read literally as rod speed (P2, {p2}) it moves the wheels about twice the obstacle height (MODEL.md §7.3: a
  0.6 s lift at 200 mm/s is longer than the 100 mm stroke, so the cylinder sits on its stop; the FMU logs a
  notice each time, see P2's messages), lifted wheels lose contact and the free pitch joint folds further: P2 is *worse*
  than FC-3DOF. Legs that follow the obstacle envelope exactly (P4, a preview controller, MODEL.md §7.4 c) come
  closest to the paper's ratio.
* **The timeline fits about 0.42 m/s, not the stated 2 m/s (MODEL.md §7.5).** The leg onsets 3.8 / 6.6 /
  10.7 s must be the moments the three axles reach the obstacle; on a 3.5 m vehicle that needs v ≤ 0.456 m/s.
  The P and H runs therefore drive at 0.42 m/s with the obstacle placed for first contact at 3.8 s, and P1's
  front axle is on the obstacle during {front} s (paper 3.8 – 5.3 s). The wheels slip while they climb
  (friction {friction}), so the vehicle averages {slowest} and the rear-frame axles are on the obstacle during
  {rear} s: from the first touch of the rear frame's front axle to the last wheel leaving the far ramp. The
  paper's 7.5 – 11.5 s is narrower, probably read off the barycentre curves rather than from wheel contact; it lies
  inside the legs' 6.6 – 12.4 s working window, as ours does. At 2 m/s (V runs) the whole crossing takes about 2 s.
* **The 150 mm results** cannot be compared with the paper: the available copy stops before that text. The
  schedule read as wheel speed (H2) moves the wheels only 100 / 120 mm, so it under-compensates a 150 mm obstacle
  (H2 {h2} against {h3} with the ideal legs).

### From the §11 prototype

* The FMU is the 3-D model of MODEL.md §0 (floating rear frame, yaw-pitch-roll joint, six tyres); §11 used the
  planar 4-DOF reduction with two lumped tyres per axle. On a full-width obstacle the two describe the same motion,
  so what remains comes from the integration. {integration} §11 used RK45 with at most 1 ms; the convergence
  study in docs/chassis-model.md puts the resulting peak-pitch differences at a few hundredths of a degree.
* **Acceleration peaks at impacts.** Peaks are read on the 7.5 ms output grid. Where a lifted wheel lands, or a
  cylinder runs into its stroke stop (a velocity jump of the leg), the acceleration is a spike of a few
  milliseconds whose sampled height depends on where the output points fall relative to it: P2's rear-frame peak
  ({p2_rear_peak}, at the end of the rear legs' return stroke) is such a landing and differs from §11 by far more
  than the smooth quantities do. RMS values and the smooth peaks agree to a few per cent. Wheel-off time is counted
  per output interval (± 7.5 ms per lift-off).
* **H2 has no §11 number; §11's 150 mm "wheel" row is H2t.** §11 lists 19.57° and a rear-frame dip of −76 mm
  for the schedule read as wheel speed at 150 mm, the peak of the run without legs (H1, {h1}). The same
  schedule on the paper's *time* clock (H2t) reproduces that row ({h2t}, rear frame {h2t_rear} mm), while H2 on
  the distance clock of MODEL.md §7.6 peaks at {h2}. On the time clock the schedule's lift, hold and return for
  that axle (6.6 – 8.3 s) run at the paper's fixed instants; they fit the 100 mm obstacle, on which the rear
  frame's front axle spends {p1_axle_window} s (P1), but the 150 mm obstacle has longer ramps and is climbed more
  slowly (the wheels slip at friction {friction}): that axle is on it during {h2t_rear_window} s ({h2t_axle_speed} on
  average against {p1_axle_speed}). The legs are back at neutral before the axle has left the plateau, and the
  joint folds as without legs (H2t's peak at t = {h2t_peak_time} s, H1's at {h1_peak_time} s). The distance clock
  runs the schedule at the pace of the travelled distance and so stretches it over the slow climb. At 100 mm both
  clocks give nearly the same result (§11: 7.06° on the time clock, 7.15° on the distance clock).
* V2 has no valid §11 number (†): the prototype clocked the schedule from t = 0 while the obstacle stood 7.6 m
  away, so its legs acted about 6 m before the obstacle. This run uses the obstacle-relative distance clock, so its
  {v2} is the first valid number for that case.
"#,
        p1 = degrees(runs, "P1"),
        p1_peak_time = value(runs, "P1", |m| format!("{:.2}", m.peak_joint_pitch_time)),
        p2 = degrees(runs, "P2"),
        p3 = degrees(runs, "P3"),
        p4 = degrees(runs, "P4"),
        h2 = degrees(runs, "H2"),
        h3 = degrees(runs, "H3"),
        v1 = degrees(runs, "V1"),
        v2 = degrees(runs, "V2"),
        h1 = degrees(runs, "H1"),
        h2t = degrees(runs, "H2t"),
        h2t_rear = value(runs, "H2t", |m| range(m.rear_rise)),
        h2t_axle_speed = value(runs, "H2t", |m| speed(m.axle_speeds[1])),
        p1_axle_speed = value(runs, "P1", |m| speed(m.axle_speeds[1])),
        p1_axle_window = value(runs, "P1", |m| window(m.axle_windows[1])),
        h2t_peak_time = value(runs, "H2t", |m| format!("{:.2}", m.peak_joint_pitch_time)),
        h1_peak_time = value(runs, "H1", |m| format!("{:.2}", m.peak_joint_pitch_time)),
        h2t_rear_window = value(runs, "H2t", |m| window(m.axle_windows[1])),
        integration = integration,
        step_tilt = step_tilt,
        lever_for_37 = lever_for_37,
        friction = friction,
        ramp = ramp,
        front = p1_window(|m| m.front_crossing),
        rear = p1_window(|m| m.rear_crossing),
    )
}

const DEFINITIONS: &str = r#"
## Definitions

* ψ = −`joint.pitch` (front frame nose up relative to the rear frame, the paper's Fig. 7 angle); ψ(0) ≈ 0.37° is
  the static equilibrium on flat ground. Peak joint pitch = max over the output points of abs(ψ(t) − ψ(0)).
* Barycentre excursions: min .. max of z(t) − z(0) of each frame's centre of mass (`frontFrame.z`, `rearFrame.z`).
* a_z: vertical acceleration of each frame's centre of mass, gravity excluded (`frontFrame.az`, `rearFrame.az`);
  RMS over the whole 15 s.
* Wheel-off time: total time with `wheel[j].contact` false, counted per output interval; wheels 1/2 are the front
  axle (left/right), 3/4 the rear frame's front legs, 5/6 its rear legs.
* Crossing windows are geometric: from the moment an axle's undeflected wheel would first touch the near ramp
  (0.0478 m before its foot for the 30° trapezoid) to the moment the last axle of the group has left the far
  ramp, using the design axle positions (MODEL.md A6) moved by the travelled distance (`distance`). "Crossed"
  means the rear axle has left the obstacle before the end of the run.
* (†) not a valid reference, see above.
"#;

/// The whole REPORT.md.
pub fn markdown(context: &Context<'_>) -> String {
    let mut out = String::new();
    out.push_str("# Reproducing Zhu, Kan, Li & Kang (2018) with the ForestryChassis FMU\n\n");
    let _ = writeln!(
        out,
        "Written by `cargo run --release -p tools -- reproduce`: {} runs of MODEL.md §7.6 (and the closed loop of issue 7, \
         LevelingController.fmu driving the legs) through the FMU's C API \
         (`{}`, GUID `{}`), 15 s each, communication step and output interval 7.5 ms (2000 steps), every output \
         recorded. Total wall time {:.1} s.\n",
        context.runs.len(),
        context.fmu.dir.display(),
        context.fmu.description.guid,
        context.wall_time.as_secs_f64()
    );
    out.push_str("## Summary\n\n");
    summary_table(&mut out, context.runs);
    out.push('\n');
    prototype_deviations(&mut out, context.runs);
    paper_comparison(&mut out, context.runs);
    out.push_str(&reasons(context.fmu, context.runs));
    out.push_str("\n## Figures\n\n");
    for figure in context.figures {
        if let Some(name) = figure.file_name().and_then(|n| n.to_str()) {
            let _ = writeln!(out, "- [`{name}`]({name})");
        }
    }
    out.push_str(
        "\nfig6: barycentre displacement of the front and rear frames, one panel per run (paper Fig. 6(a) FC-3DOF, \
         6(b) FC-3DOF&LW); fig7: joint pitch ψ of every run (paper Fig. 7); fig9: vertical accelerations of the \
         front and rear frames (paper Fig. 9), one row per run. Shaded: the crossing windows (each panel's own run; \
         in fig7 those of the set's first run).\n",
    );
    out.push_str("\n## Runs\n");
    for run in context.runs {
        run_table(&mut out, run);
    }
    out.push_str(DEFINITIONS);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmu::fmus::forestry_chassis::ForestryChassis;
    use fmu::model::chassis::integrator_description;

    fn chassis_description() -> FmiModelDescription {
        let description = match crate::describe::describe::<ForestryChassis>() {
            Ok(d) => d,
            Err(e) => panic!("{e}"),
        };
        match modeldescription::from_xml(&description.model_description_xml) {
            Ok(d) => d,
            Err(e) => panic!("{e}"),
        }
    }

    fn max_step(
        description: &mut FmiModelDescription,
    ) -> &mut modeldescription::schema::ScalarVariable {
        match description
            .model_variables
            .variables
            .iter_mut()
            .find(|v| v.name == MAX_STEP)
        {
            Some(v) => v,
            None => panic!("no {MAX_STEP}"),
        }
    }

    #[test]
    fn the_integration_sentence_is_the_fmus_own_description_of_its_integrator() {
        let sentence = integration_sentence(&chassis_description(), &[]);
        assert!(sentence.contains(&integrator_description()), "{sentence}");
        assert!(sentence.contains("(1e-5 by default"), "{sentence}");
        assert!(
            sentence.contains("`solver.maxStep` = 7.500 ms in every run"),
            "{sentence}"
        );
        assert!(
            sentence.contains("it takes 1 sub-step per 7.5 ms"),
            "{sentence}"
        );
        assert!(!sentence.contains("fixed-step"), "{sentence}");
    }

    #[test]
    fn the_integration_sentence_follows_the_model_description() {
        let mut description = chassis_description();
        let variable = max_step(&mut description);
        variable.description = Some("Fixed-step Euler".to_owned());
        if let VariableType::Real(real) = &mut variable.ty {
            real.start = Some(0.002);
        }
        let sentence = integration_sentence(&description, &[]);
        assert!(sentence.contains("\"Fixed-step Euler\""), "{sentence}");
        assert!(sentence.contains("= 2.000 ms"), "{sentence}");
        assert!(
            sentence.contains("it takes 4 sub-steps per 7.5 ms"),
            "{sentence}"
        );
        let set = integration_sentence(&description, &[StartValue::Real(0.001)]);
        assert!(set.contains("as the scenarios set it (1.000 ms)"), "{set}");
        max_step(&mut description).description = None;
        let missing = integration_sentence(&description, &[]);
        assert!(missing.contains("has no solver.maxStep"), "{missing}");
    }

    #[test]
    fn the_fmus_documentation_page_describes_the_same_integrator() {
        let description = match crate::describe::describe::<ForestryChassis>() {
            Ok(d) => d,
            Err(e) => panic!("{e}"),
        };
        assert!(description
            .documentation
            .contains(&integrator_description()));
        assert!(!description.documentation.contains("{integrator}"));
    }
}

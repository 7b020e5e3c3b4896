//! Speed where co-simulation lives (issue 16, docs/performance.md), through the C API and paired
//! with a baseline build in the same process.
//!
//! Figures (each the median over repetitions of one whole run):
//! * P3 of ForestryChassis (the default experiment, 15 s) at communication steps of 7.5, 1 and
//!   0.1 ms, every Real output read with one `fmi2GetReal` after every step, inputs unchanged;
//! * the same at 7.5 and 1 ms with one input (`drive.speed`) set to a new value before every
//!   step, as a closed loop does (the values alternate by 10⁻⁹ m/s, far below anything the
//!   peaks show, so the run is still P3);
//! * P3 at 1 ms, inputs unchanged, every Real output but the terrain scanner's 32 read (a
//!   master that does not use the scanner, whose scan is then never computed);
//! * LuffingWheelLeg in force mode (the hydraulic coupling of tools/python/hydraulic_leg.py) at
//!   0.1 ms for 1 s, started off its stops and kept off them (checked), both applied forces set
//!   before every step, the two cylinder lengths read after it (what that master reads), per
//!   `fmi2DoStep`;
//! * real time (hardware in the loop): P3 at 1 ms with `drive.speed` changed before every step
//!   and every Real output read after it, each step timed on its own, in both `solver.mode`s
//!   (the baseline's only mode where it has no `solver.mode`): the median, the 99.9th
//!   percentile and the maximum over every step of every run, of `fmi2DoStep` alone and of the
//!   whole cycle (set, step, get). A rig runs its plant at real-time priority; as root,
//!   `chrt -f 10 cargo bench …` does that here (not the default: it takes a core from whatever
//!   else runs).
//!
//! `cargo bench -p fmu-tests --bench cosim` measures this build (`target/fmu`, after
//! `cargo run --release -p tools -- build`). With `-- --baseline <git revision>` (a branch, tag
//! or hash; `COSIM_BASELINE=<rev>` does the same) it also builds that revision's FMUs once into
//! `<target>/bench-baseline/<hash>/` (its sources by `git archive`, then `tools build` there with
//! its own target directory; later runs reuse the cache), dlopens them beside this build's and
//! runs every figure of both by turns (alternating which goes first, so both see the same moments
//! of a machine whose speed drifts) and prints the ratio this build / baseline per pair. The two
//! builds' libraries have different paths, so both live in one process. `-- --quick` runs fewer
//! repetitions, `-- --only <part of a name>` the matching figures only, `-- --once` one run of each
//! (for `valgrind --tool=callgrind`). Results are written to
//! `<target>/bench/cosim.json`.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;
use std::time::Instant;

use fmu_tests::description::VariableType;
use fmu_tests::robust::{named_outputs_of_type, outputs_of_type};
use fmu_tests::{Fmu, Instance, Status};

const CHASSIS: &str = "ForestryChassis";
const LEG: &str = "LuffingWheelLeg";
/// The default experiment of the chassis (P3).
const P3_STOP: f64 = 15.0;
/// The leg run: 1 s at 0.1 ms.
const LEG_STOP: f64 = 1.0;
const LEG_STEP: f64 = 1e-4;
/// The wheel load of tools/python/hydraulic_leg.py (1/6 of the vehicle weight, N).
const WHEEL_LOAD: f64 = 1815.0;

fn target_dir() -> PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| fmu_tests::locate::workspace_root().join("target"))
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_default()
}

fn median(values: &[f64]) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    }
}

/// One build's FMUs.
struct Build {
    label: String,
    chassis: Arc<Fmu>,
    leg: Arc<Fmu>,
}

impl Build {
    fn from_tree(label: &str, fmu_dir: &Path) -> Result<Self, String> {
        Ok(Self {
            label: label.to_owned(),
            chassis: Fmu::load_tree(fmu_dir.join(CHASSIS), CHASSIS)?,
            leg: Fmu::load_tree(fmu_dir.join(LEG), LEG)?,
        })
    }
}

/// `fmi2SetReal` straight through the function pointer.
fn set_real(instance: &Instance, vrs: &[u32], values: &[f64]) -> i32 {
    // SAFETY: both arrays have `vrs.len()` elements; the component is alive.
    unsafe {
        (instance.fmu().library.set_real)(
            instance.component(),
            vrs.as_ptr(),
            vrs.len(),
            values.as_ptr(),
        )
    }
}

/// One figure: a run of one build, returning its wall time (s) per unit (the whole run for P3,
/// one `fmi2DoStep` for the leg).
#[derive(Clone, Copy)]
enum Figure {
    /// P3 at this communication step; `changing`: `drive.speed` set anew before every step.
    P3 { step: f64, changing: bool },
    /// P3 at this step, inputs unchanged, every Real output but the terrain scanner's read (a
    /// master that does not use the scanner: issue 16's "an output costs nothing when nobody
    /// reads it"; a build without the scanner reads all of its outputs).
    P3WithoutScanner { step: f64 },
    /// The force-mode leg at 0.1 ms, forces set before every step, lengths read after it.
    LegForce,
}

impl Figure {
    fn name(&self) -> String {
        match self {
            Figure::P3 { step, changing } => format!(
                "p3_{}ms_{}",
                step * 1e3,
                if *changing {
                    "input_changed_every_step"
                } else {
                    "inputs_unchanged"
                }
            ),
            Figure::P3WithoutScanner { step } => {
                format!("p3_{}ms_inputs_unchanged_scanner_not_read", step * 1e3)
            }
            Figure::LegForce => "leg_force_mode_0.1ms_per_do_step".to_owned(),
        }
    }

    fn unit(&self) -> &'static str {
        match self {
            Figure::P3 { .. } | Figure::P3WithoutScanner { .. } => "s per P3 run (15 s simulated)",
            Figure::LegForce => "s per fmi2DoStep",
        }
    }

    fn run(&self, build: &Build) -> f64 {
        match *self {
            Figure::P3 { step, changing } => p3(&build.chassis, step, changing, true),
            Figure::P3WithoutScanner { step } => p3(&build.chassis, step, false, false),
            Figure::LegForce => leg_force(&build.leg),
        }
    }
}

/// P3 through the C API: instantiate … stepping with every Real output (`scanner`: also the
/// terrain scanner's) read after each step … free; wall time of the whole run (s).
fn p3(fmu: &Arc<Fmu>, step: f64, changing: bool, scanner: bool) -> f64 {
    let vrs: Vec<u32> = named_outputs_of_type(fmu, VariableType::Real)
        .into_iter()
        .filter(|(name, _)| scanner || !name.starts_with("scanner."))
        .map(|(_, vr)| vr)
        .collect();
    let mut values = vec![0.0; vrs.len()];
    let speed = [fmu.vr("drive.speed")];
    let steps = (P3_STOP / step).round() as usize;
    let start = Instant::now();
    let mut instance = fmu.instantiate("bench");
    instance.initialize(Some(P3_STOP));
    for index in 0..steps {
        if changing {
            let value = if index % 2 == 0 { 0.42 + 1e-9 } else { 0.42 };
            assert_eq!(set_real(&instance, &speed, &[value]), 0);
        }
        let status = instance.do_step(index as f64 * step, step);
        assert_eq!(status, Status::Ok, "{}", instance.log().dump());
        assert_eq!(instance.get_real_into(&vrs, &mut values), 0);
    }
    let wall = start.elapsed().as_secs_f64();
    instance.free();
    wall
}

/// The per-step wall times (s) of P3 at 1 ms in `solver.mode` = `mode` (`None`: the build's
/// default, for a build without the parameter), `drive.speed` set anew before every step and
/// every Real output read after it: (`fmi2DoStep` alone, the whole set-step-get cycle).
fn p3_step_times(fmu: &Arc<Fmu>, mode: Option<i32>) -> StepTimes {
    let step = REAL_TIME_STEP;
    let vrs = outputs_of_type(fmu, VariableType::Real);
    let mut values = vec![0.0; vrs.len()];
    let speed = [fmu.vr("drive.speed")];
    let steps = (P3_STOP / step).round() as usize;
    let (mut stepping, mut cycles) = (Vec::with_capacity(steps), Vec::with_capacity(steps));
    let mut instance = fmu.instantiate("real-time");
    instance.initialize_with(Some(P3_STOP), |i| {
        if let Some(mode) = mode {
            assert_eq!(i.set_integer(&[i.vr("solver.mode")], &[mode]), Status::Ok);
        }
    });
    for index in 0..steps {
        let value = if index % 2 == 0 { 0.42 + 1e-9 } else { 0.42 };
        let cycle = Instant::now();
        assert_eq!(set_real(&instance, &speed, &[value]), 0);
        let started = Instant::now();
        let status = instance.do_step(index as f64 * step, step);
        let stepped = started.elapsed();
        assert_eq!(instance.get_real_into(&vrs, &mut values), 0);
        let whole = cycle.elapsed();
        assert_eq!(status, Status::Ok, "{}", instance.log().dump());
        stepping.push(stepped.as_secs_f64());
        cycles.push(whole.as_secs_f64());
    }
    instance.free();
    (stepping, cycles)
}

/// One run's per-step (`fmi2DoStep`, set-step-get cycle) times (s).
type StepTimes = (Vec<f64>, Vec<f64>);
/// Which of a run's per-step times.
type TimesOf = fn(&StepTimes) -> &Vec<f64>;

fn do_step_of(run: &StepTimes) -> &Vec<f64> {
    &run.0
}

fn cycle_of(run: &StepTimes) -> &Vec<f64> {
    &run.1
}

/// The communication step of the real-time figures (s).
const REAL_TIME_STEP: f64 = 0.001;

/// The `q`-quantile (0 … 1) of `values` by the nearest rank.
fn quantile(values: &[f64], q: f64) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    if sorted.is_empty() {
        return f64::NAN;
    }
    let rank = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[rank - 1]
}

/// Median, 99.9th percentile and maximum of per-step times (s).
fn spread(values: &[f64]) -> (f64, f64, f64) {
    (
        median(values),
        quantile(values, 0.999),
        values.iter().copied().fold(f64::NAN, f64::max),
    )
}

/// The real-time figures: P3 at 1 ms per step in both solver modes of this build and in the
/// baseline's default mode, `runs` runs each by turns, every step of every run pooled. Returns
/// the JSON fragment.
fn real_time(current: &Build, baseline: Option<&Build>, runs: usize) -> String {
    let has_mode = |build: &Build| build.chassis.description.variable("solver.mode").is_some();
    let mut cases: Vec<(String, &Build, Option<i32>)> = Vec::new();
    for build in std::iter::once(current).chain(baseline) {
        let name = if std::ptr::eq(build, current) {
            "this build"
        } else {
            "baseline"
        };
        if has_mode(build) {
            cases.push((format!("{name}, variable step"), build, Some(0)));
            cases.push((format!("{name}, fixed step"), build, Some(1)));
        } else {
            cases.push((format!("{name} (no solver.mode)"), build, None));
        }
    }
    // A warm-up run of each, then the runs by turns.
    for (_, build, mode) in &cases {
        p3_step_times(&build.chassis, *mode);
    }
    // Per case: each run's (fmi2DoStep, cycle) times, step by step.
    let mut measured: Vec<Vec<StepTimes>> = vec![Vec::new(); cases.len()];
    for _ in 0..runs {
        for ((_, build, mode), runs_of_case) in cases.iter().zip(measured.iter_mut()) {
            runs_of_case.push(p3_step_times(&build.chassis, *mode));
        }
    }
    println!(
        "real time: P3 at 1 ms, drive.speed changed before every step, all Real outputs read \
         after it, {runs} runs × {} steps (goal in fixed step: max ≤ 3× median, p99.9 ≤ 50 µs); \
         \"every step\": all steps of all runs pooled; \"per-step minimum\": each step's least \
         time over the runs (the runs make the same calls, so a step's work is the same in each; \
         what the minimum removes is what did not hit that step in every run: preemption, \
         interrupts, the host)",
        (P3_STOP / REAL_TIME_STEP).round()
    );
    let mut json = String::from("  \"real_time_1ms\": {\n");
    for (index, ((name, _, _), runs_of_case)) in cases.iter().zip(&measured).enumerate() {
        let pooled = |part: TimesOf| -> Vec<f64> {
            runs_of_case
                .iter()
                .flat_map(|run| part(run).iter().copied())
                .collect()
        };
        let least = |part: TimesOf| -> Vec<f64> {
            let steps = runs_of_case.first().map_or(0, |run| part(run).len());
            (0..steps)
                .map(|step| {
                    runs_of_case
                        .iter()
                        .filter_map(|run| part(run).get(step).copied())
                        .fold(f64::INFINITY, f64::min)
                })
                .collect()
        };
        let mut fields = Vec::new();
        for (label, key, values) in [
            ("fmi2DoStep, every step", "do_step", pooled(do_step_of)),
            (
                "fmi2DoStep, per-step minimum",
                "do_step_least",
                least(do_step_of),
            ),
            ("set+step+get, every step", "cycle", pooled(cycle_of)),
            (
                "set+step+get, per-step minimum",
                "cycle_least",
                least(cycle_of),
            ),
        ] {
            let (middle, tail, most) = spread(&values);
            println!(
                "  {name:<30} {label:<31} median {:>10}  p99.9 {:>10}  max {:>10}  \
                 (max/median {:.1})",
                show(middle),
                show(tail),
                show(most),
                most / middle
            );
            fields.push(format!(
                "\"{key}_median\": {middle:e}, \"{key}_p99_9\": {tail:e}, \"{key}_max\": {most:e}"
            ));
        }
        json.push_str(&format!(
            "    \"{name}\": {{ {}, \"runs\": {runs} }}{}\n",
            fields.join(", "),
            if index + 1 < cases.len() { "," } else { "" }
        ));
    }
    json.push_str("  },\n");
    json
}

/// Every Real output of P3 at 7.5 ms after every step, for comparing two builds' results: the
/// outputs' names, and per step their values in that order.
struct Trace {
    names: Vec<String>,
    steps: Vec<Vec<f64>>,
}

fn p3_trace(fmu: &Arc<Fmu>) -> Trace {
    let outputs = named_outputs_of_type(fmu, VariableType::Real);
    let vrs: Vec<u32> = outputs.iter().map(|(_, vr)| *vr).collect();
    let step = 0.0075;
    let mut steps = Vec::new();
    let mut instance = fmu.instantiate("trace");
    instance.initialize(Some(P3_STOP));
    for index in 0..(P3_STOP / step).round() as usize {
        let mut values = vec![0.0; vrs.len()];
        assert_eq!(instance.do_step(index as f64 * step, step), Status::Ok);
        assert_eq!(instance.get_real_into(&vrs, &mut values), 0);
        steps.push(values);
    }
    instance.free();
    Trace {
        names: outputs.into_iter().map(|(name, _)| name).collect(),
        steps,
    }
}

/// Compares two traces output by output, matched by name (a build with outputs added or
/// reordered compares only what both have): the values compared, how many differ in any bit,
/// the largest difference with the output it is in, and the outputs only one build has.
fn compare_traces(ours: &Trace, theirs: &Trace) -> String {
    let position_of_theirs: std::collections::HashMap<&str, usize> = theirs
        .names
        .iter()
        .enumerate()
        .map(|(index, name)| (name.as_str(), index))
        .collect();
    let shared: Vec<(usize, usize)> = ours
        .names
        .iter()
        .enumerate()
        .filter_map(|(mine, name)| position_of_theirs.get(name.as_str()).map(|&t| (mine, t)))
        .collect();
    let (mut compared, mut differing) = (0_usize, 0_usize);
    let mut largest = (0.0_f64, "");
    for (mine, other) in ours.steps.iter().zip(&theirs.steps) {
        for &(m, t) in &shared {
            let (a, b) = (mine[m], other[t]);
            compared += 1;
            if a.to_bits() != b.to_bits() {
                differing += 1;
                let difference = (a - b).abs();
                if difference > largest.0 || (difference.is_nan() && !largest.0.is_nan()) {
                    largest = (difference, ours.names[m].as_str());
                }
            }
        }
    }
    let only = |a: &Trace, b: &Trace| a.names.iter().filter(|n| !b.names.contains(n)).count();
    format!(
        "{differing} of {compared} values ({} outputs both builds have, matched by name) differ \
         from the baseline's (largest difference {:e}{}); outputs only in this build: {}, only \
         in the baseline: {}",
        shared.len(),
        largest.0,
        if largest.1.is_empty() {
            String::new()
        } else {
            format!(", in {}", largest.1)
        },
        only(ours, theirs),
        only(theirs, ours)
    )
}

/// Where the force-mode leg starts: off both cylinders' stops (strokes 0.15–0.25 m and
/// 0.32–0.48 m), as tests/python/test_model_exchange.py's `FORCE_MODE`. The default start
/// lengths put the lifting cylinder on its longest stop (0.25 m), where the leg stays held the
/// whole second: the figure then measured the held case, not the free leg a hydraulic coupling
/// moves.
const LEG_START: [(&str, f64); 2] = [("liftCylinder.length0", 0.2), ("dropCylinder.length0", 0.4)];

/// The force-mode leg of tools/python/hydraulic_leg.py: started off its stops ([`LEG_START`]) and
/// held there by the forces of its inverse statics at that pose, each force perturbed by a small
/// oscillation set before every step (a hydraulic FMU's forces change every step), the two
/// lengths read after it. Wall time per `fmi2DoStep` including those calls (s). The lengths read
/// are checked to stay off the stops for the whole run (the range is tracked in the timed loop:
/// two comparisons a step, the same in both builds).
fn leg_force(fmu: &Arc<Fmu>) -> f64 {
    let forces = [
        fmu.vr("liftCylinder.appliedForce"),
        fmu.vr("dropCylinder.appliedForce"),
    ];
    let lengths = [fmu.vr("liftCylinder.length"), fmu.vr("dropCylinder.length")];
    let load = fmu.vr("wheel.force.y");
    let actuation = fmu.vr("actuation");
    let start_vrs = LEG_START.map(|(name, _)| fmu.vr(name));
    let start_lengths = LEG_START.map(|(_, length)| length);
    // The holding forces: the leg's own inverse statics in velocity mode at the start pose.
    let mut statics = fmu.instantiate("statics");
    statics.initialize_with(None, |i| {
        assert_eq!(i.set_real(&start_vrs, &start_lengths), Status::Ok);
        assert_eq!(i.set_real(&[load], &[-WHEEL_LOAD]), Status::Ok);
    });
    let (status, holding) =
        statics.get_real(&[fmu.vr("liftCylinder.force"), fmu.vr("dropCylinder.force")]);
    assert_eq!(status, Status::Ok);
    statics.free();
    let mut instance = fmu.instantiate("leg");
    instance.initialize_with(Some(LEG_STOP), |i| {
        assert_eq!(i.set_real(&start_vrs, &start_lengths), Status::Ok);
        assert_eq!(i.set_real(&[load], &[-WHEEL_LOAD]), Status::Ok);
        assert_eq!(i.set_integer(&[actuation], &[1]), Status::Ok);
    });
    let strokes = [
        ("liftCylinder.minLength", "liftCylinder.maxLength"),
        ("dropCylinder.minLength", "dropCylinder.maxLength"),
    ]
    .map(|(shortest, longest)| {
        let (status, stroke) = instance.get_real(&[fmu.vr(shortest), fmu.vr(longest)]);
        assert_eq!(status, Status::Ok);
        (stroke[0], stroke[1])
    });
    let steps = (LEG_STOP / LEG_STEP).round() as usize;
    let mut read = [0.0; 2];
    let mut reached = [(f64::INFINITY, f64::NEG_INFINITY); 2];
    let start = Instant::now();
    for index in 0..steps {
        let time = index as f64 * LEG_STEP;
        // ±1 % at 50 Hz: the leg moves, no stop is reached (checked below).
        let wiggle = 1.0 + 0.01 * (2.0 * std::f64::consts::PI * 50.0 * time).sin();
        let applied = [holding[0] * wiggle, holding[1] * wiggle];
        assert_eq!(set_real(&instance, &forces, &applied), 0);
        let status = instance.do_step(time, LEG_STEP);
        assert_eq!(status, Status::Ok, "{}", instance.log().dump());
        assert_eq!(instance.get_real_into(&lengths, &mut read), 0);
        for ((shortest, longest), length) in reached.iter_mut().zip(read) {
            *shortest = shortest.min(length);
            *longest = longest.max(length);
        }
    }
    let per_step = start.elapsed().as_secs_f64() / steps as f64;
    instance.free();
    for (((shortest, longest), (min, max)), (name, _)) in reached.iter().zip(strokes).zip(LEG_START)
    {
        assert!(
            min < *shortest && *longest < max,
            "{name}: the leg reached a stop ({shortest}..{longest} m over the run, stroke {min}..{max} m)"
        );
    }
    per_step
}

/// The full hash of `revision` in this repository.
fn resolve(revision: &str) -> Result<String, String> {
    let output = Command::new("git")
        .args(["rev-parse", "--verify", &format!("{revision}^{{commit}}")])
        .current_dir(fmu_tests::locate::workspace_root())
        .output()
        .map_err(|e| format!("cannot run git: {e}"))?;
    if !output.status.success() {
        return Err(format!(
            "git rev-parse {revision}: {}",
            String::from_utf8_lossy(&output.stderr).trim()
        ));
    }
    Ok(String::from_utf8_lossy(&output.stdout).trim().to_owned())
}

/// The FMU folder of `revision`'s build, built into the cache on first use.
fn baseline_fmus(revision: &str) -> Result<(String, PathBuf), String> {
    let hash = resolve(revision)?;
    let cache = target_dir().join("bench-baseline").join(&hash);
    let fmu_dir = cache.join("target").join("fmu");
    let ready = [CHASSIS, LEG]
        .iter()
        .all(|name| fmu_dir.join(name).join("modelDescription.xml").is_file());
    if ready {
        return Ok((hash, fmu_dir));
    }
    let sources = cache.join("src");
    if !sources.join("Cargo.toml").is_file() {
        std::fs::create_dir_all(&sources)
            .map_err(|e| format!("cannot create {}: {e}", sources.display()))?;
        // The revision's tracked files only (no worktree registered in the repository).
        let archive = Command::new("git")
            .args(["archive", "--format=tar", &hash])
            .current_dir(fmu_tests::locate::workspace_root())
            .stdout(std::process::Stdio::piped())
            .spawn()
            .map_err(|e| format!("cannot run git archive: {e}"))?;
        let stdout = archive
            .stdout
            .ok_or_else(|| "git archive gave no output".to_owned())?;
        let unpacked = Command::new("tar")
            .arg("-x")
            .current_dir(&sources)
            .stdin(stdout)
            .status()
            .map_err(|e| format!("cannot run tar: {e}"))?;
        if !unpacked.success() {
            return Err(format!(
                "unpacking {hash} into {} failed",
                sources.display()
            ));
        }
    }
    eprintln!(
        "building the baseline {revision} ({hash}) in {} (once; cached)",
        cache.display()
    );
    let built = Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()))
        .args([
            "run",
            "--release",
            "-p",
            "tools",
            "--",
            "build",
            "--platforms",
            "linux64",
        ])
        .current_dir(&sources)
        .env("CARGO_TARGET_DIR", cache.join("target"))
        .status()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    if !built.success() {
        return Err(format!("building the baseline {hash} failed ({built})"));
    }
    Ok((hash, fmu_dir))
}

struct Row {
    name: String,
    unit: &'static str,
    current: Vec<f64>,
    baseline: Vec<f64>,
    ratios: Vec<f64>,
    /// Each run over a run of P3 at 7.5 ms of the same build right after it (P3 rows only), so
    /// that the cost relative to 7.5 ms compares runs of the same moment.
    relative_current: Vec<f64>,
    relative_baseline: Vec<f64>,
}

fn show(seconds: f64) -> String {
    if seconds >= 1e-3 {
        format!("{:.2} ms", seconds * 1e3)
    } else if seconds >= 1e-6 {
        format!("{:.3} µs", seconds * 1e6)
    } else {
        format!("{:.1} ns", seconds * 1e9)
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.iter().any(|a| a == "--quick");
    let once = args.iter().any(|a| a == "--once");
    let revision = args
        .iter()
        .position(|a| a == "--baseline")
        .and_then(|i| args.get(i + 1).cloned())
        .or_else(|| std::env::var("COSIM_BASELINE").ok());
    let current = match Build::from_tree("this build", &target_dir().join("fmu")) {
        Ok(build) => build,
        Err(e) => panic!("{e} (run `cargo run --release -p tools -- build` first)"),
    };
    let baseline = revision.as_deref().map(|revision| {
        let (hash, dir) = baseline_fmus(revision).unwrap_or_else(|e| panic!("{e}"));
        let build = Build::from_tree(&format!("baseline {revision} ({hash})"), &dir)
            .unwrap_or_else(|e| panic!("{e}"));
        (hash, build)
    });
    println!(
        "{} against {}; load average {}",
        current.chassis.library_path().display(),
        baseline
            .as_ref()
            .map_or("no baseline".to_owned(), |(_, b)| b.label.clone()),
        load_average()
    );
    // The default 7.5 ms results of both builds, value for value.
    if let Some((_, b)) = &baseline {
        let (ours, theirs) = (p3_trace(&current.chassis), p3_trace(&b.chassis));
        println!(
            "P3 at 7.5 ms, every Real output after every step: {}",
            compare_traces(&ours, &theirs)
        );
    }
    let figures = [
        Figure::P3 {
            step: 0.0075,
            changing: false,
        },
        Figure::P3 {
            step: 0.001,
            changing: false,
        },
        Figure::P3 {
            step: 0.0001,
            changing: false,
        },
        Figure::P3 {
            step: 0.0075,
            changing: true,
        },
        Figure::P3 {
            step: 0.001,
            changing: true,
        },
        Figure::P3WithoutScanner { step: 0.001 },
        Figure::LegForce,
    ];
    // `--only <part of a name>` runs the matching figures alone (for a profiler).
    let only = args
        .iter()
        .position(|a| a == "--only")
        .and_then(|i| args.get(i + 1).cloned());
    let mut rows = Vec::new();
    for figure in figures.into_iter().filter(|f| {
        only.as_ref()
            .is_none_or(|part| f.name().contains(part.as_str()))
    }) {
        // Fewer repetitions of the long runs (P3 at 0.1 ms is 150 000 steps).
        let pairs = match (figure, quick) {
            (Figure::P3 { step, .. }, _) if step < 5e-4 => {
                if quick {
                    3
                } else {
                    5
                }
            }
            (_, true) => 5,
            _ => 11,
        };
        // `--once`: one run of this build, no warm-up (for instruction counts under callgrind).
        if once {
            println!(
                "{:<44} {:>10} (one run)",
                figure.name(),
                show(figure.run(&current))
            );
            continue;
        }
        // A warm-up run of each.
        figure.run(&current);
        if let Some((_, b)) = &baseline {
            figure.run(b);
        }
        let mut row = Row {
            name: figure.name(),
            unit: figure.unit(),
            current: Vec::new(),
            baseline: Vec::new(),
            ratios: Vec::new(),
            relative_current: Vec::new(),
            relative_baseline: Vec::new(),
        };
        // A run, and (for the fine P3 figures) its ratio to a 7.5 ms run of the same build
        // taken right after it.
        let reference = Figure::P3 {
            step: 0.0075,
            changing: false,
        };
        let relative_to_coarse = matches!(figure, Figure::P3 { step, changing } if step < 0.0075 || changing)
            || matches!(figure, Figure::P3WithoutScanner { .. });
        let measure = |build: &Build| {
            let value = figure.run(build);
            let relative = relative_to_coarse.then(|| value / reference.run(build));
            (value, relative)
        };
        for pair in 0..pairs {
            match &baseline {
                Some((_, b)) => {
                    let (theirs, ours) = if pair % 2 == 0 {
                        let theirs = measure(b);
                        (theirs, measure(&current))
                    } else {
                        let ours = measure(&current);
                        (measure(b), ours)
                    };
                    row.current.push(ours.0);
                    row.baseline.push(theirs.0);
                    row.ratios.push(ours.0 / theirs.0);
                    row.relative_current.extend(ours.1);
                    row.relative_baseline.extend(theirs.1);
                }
                None => {
                    let ours = measure(&current);
                    row.current.push(ours.0);
                    row.relative_current.extend(ours.1);
                }
            }
        }
        match &baseline {
            Some(_) => println!(
                "{:<44} this build {:>10}  baseline {:>10}  ratio {:.3} (median of {} pairs)",
                row.name,
                show(median(&row.current)),
                show(median(&row.baseline)),
                median(&row.ratios),
                pairs
            ),
            None => println!(
                "{:<44} {:>10} (median of {} runs)",
                row.name,
                show(median(&row.current)),
                pairs
            ),
        }
        rows.push(row);
    }
    if once {
        if only
            .as_ref()
            .is_some_and(|part| "real_time".contains(part.as_str()))
        {
            real_time(&current, None, 1);
        }
        return;
    }
    let real_time_json = if only
        .as_ref()
        .is_none_or(|part| "real_time".contains(part.as_str()))
    {
        real_time(
            &current,
            baseline.as_ref().map(|(_, b)| b),
            if quick { 2 } else { 5 },
        )
    } else {
        String::new()
    };
    // The goals, as ratios between figures of the same build.
    let relative = |name: &str, of_baseline: bool| {
        rows.iter().find(|r| r.name == name).map_or(f64::NAN, |r| {
            median(if of_baseline {
                &r.relative_baseline
            } else {
                &r.relative_current
            })
        })
    };
    let goals = [
        ("p3_1ms_inputs_unchanged", 2.5),
        ("p3_0.1ms_inputs_unchanged", 12.0),
        ("p3_1ms_input_changed_every_step", 4.0),
        // The same goal as the first, for a master that reads no scanner output.
        ("p3_1ms_inputs_unchanged_scanner_not_read", 2.5),
    ];
    if goals
        .iter()
        .any(|(name, _)| rows.iter().any(|r| r.name == *name))
    {
        println!(
            "cost relative to P3 at 7.5 ms, each run over a 7.5 ms run right after it (goal):"
        );
    }
    for (name, goal) in goals
        .iter()
        .filter(|(name, _)| rows.iter().any(|r| r.name == *name))
    {
        let (ours, theirs) = (relative(name, false), relative(name, true));
        println!("  {name:<42} this build {ours:>6.2}×  baseline {theirs:>6.2}×  (goal ≤ {goal}×)");
    }
    let mut json = format!(
        "{{\n  \"bench\": \"tests/benches/cosim.rs\",\n  \"library\": \"{}\",\n  \"baseline\": {},\n  \"load_average\": \"{}\",\n  \"results\": {{\n",
        current.chassis.library_path().display(),
        baseline
            .as_ref()
            .map_or("null".to_owned(), |(hash, _)| format!("\"{hash}\"")),
        load_average()
    );
    for (index, row) in rows.iter().enumerate() {
        json.push_str(&format!(
            "    \"{}\": {{ \"unit\": \"{}\", \"this_build_median\": {:e}, \"baseline_median\": {:e}, \"ratio_median\": {:e}, \"relative_to_7_5ms_this_build\": {:e}, \"relative_to_7_5ms_baseline\": {:e}, \"pairs\": {} }}{}\n",
            row.name,
            row.unit,
            median(&row.current),
            median(&row.baseline),
            median(&row.ratios),
            median(&row.relative_current),
            median(&row.relative_baseline),
            row.current.len(),
            if index + 1 < rows.len() { "," } else { "" }
        ));
    }
    json.push_str("  },\n");
    json.push_str(&real_time_json);
    json.push_str(&format!("  \"pairs_of_figures\": {}\n}}\n", rows.len()));
    let dir = target_dir().join("bench");
    let path = dir.join("cosim.json");
    match std::fs::create_dir_all(&dir).and_then(|()| std::fs::write(&path, json)) {
        Ok(()) => println!("wrote {}", path.display()),
        Err(error) => eprintln!("cannot write {}: {error}", path.display()),
    }
}

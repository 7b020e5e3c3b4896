//! Speed through the C API (issue 6, docs/performance.md), as an importer sees it: the built
//! `target/fmu/ForestryChassis` is dlopened by the importer of `tests/src`.
//!
//! * `p3_capi`: the paper scenario P3 exactly as issue 6 says: instantiate, set up, initialize,
//!   2000 × `fmi2DoStep` of 7.5 ms, `fmi2GetReal` of every Real output after each step, free;
//! * `shell_do_step`: the shell's own cost per `fmi2DoStep` (the test probe, whose model does
//!   one addition per step), and `*_get_real_all`: one `fmi2GetReal` of all Real outputs;
//! * memory per instance (heap in use, by glibc's `mallinfo2`, plus `size_of`);
//! * throughput of N instances on N threads (each runs P3), relative to N times one thread.
//!
//! `cargo bench -p fmu-tests --bench capi` (after `cargo run --release -p tools -- build` and
//! `cargo build --release -p probe-fmu` with the same target directory) prints the median,
//! minimum and maximum of at least ten runs and writes `<target>/bench/capi.json`. With
//! `CAPI_BASELINE_TREE=<another target>/fmu/ForestryChassis` it also runs P3 of that build and
//! of this one by turns (33 pairs, alternating which goes first) and reports both and the ratio
//! per pair.

use std::sync::Arc;
use std::time::Instant;

use fmu_tests::description::VariableType;
use fmu_tests::robust::outputs_of_type;
use fmu_tests::{Fmu, Instance, Status};

const CHASSIS: &str = "ForestryChassis";
const STEP: f64 = 0.0075;
const STEPS: usize = 2000;

/// glibc's `struct mallinfo2` (all `size_t`).
#[repr(C)]
#[derive(Default)]
struct MallInfo2 {
    arena: usize,
    ordblks: usize,
    smblks: usize,
    hblks: usize,
    hblkhd: usize,
    usmblks: usize,
    fsmblks: usize,
    uordblks: usize,
    fordblks: usize,
    keepcost: usize,
}

extern "C" {
    fn mallinfo2() -> MallInfo2;
}

/// Bytes of heap in use by the whole process (small blocks plus mmapped ones).
fn heap_in_use() -> usize {
    // SAFETY: mallinfo2 takes no arguments and returns a plain struct (glibc ≥ 2.33).
    let info = unsafe { mallinfo2() };
    info.uordblks + info.hblkhd
}

struct Summary {
    name: String,
    unit: &'static str,
    median: f64,
    min: f64,
    max: f64,
    runs: usize,
}

fn summary(name: &str, unit: &'static str, mut values: Vec<f64>) -> Summary {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    let median = if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    };
    Summary {
        name: name.to_owned(),
        unit,
        median,
        min: values[0],
        max: values[n - 1],
        runs: n,
    }
}

/// P3 through the C API; returns (whole run, stepping loop only) in seconds.
fn p3_capi(fmu: &Arc<Fmu>, vrs: &[u32], values: &mut [f64]) -> (f64, f64) {
    let start = Instant::now();
    let mut instance = fmu.instantiate("bench");
    instance.initialize(Some(STEPS as f64 * STEP));
    let loop_start = Instant::now();
    for index in 0..STEPS {
        let status = instance.do_step(index as f64 * STEP, STEP);
        assert_eq!(status, Status::Ok, "{}", instance.log().dump());
        assert_eq!(instance.get_real_into(vrs, values), 0);
    }
    let looped = loop_start.elapsed().as_secs_f64();
    instance.free();
    (start.elapsed().as_secs_f64(), looped)
}

fn per_call(iterations: usize, mut call: impl FnMut(usize)) -> f64 {
    let start = Instant::now();
    for index in 0..iterations {
        call(index);
    }
    start.elapsed().as_secs_f64() / iterations as f64
}

fn target_dir() -> std::path::PathBuf {
    std::env::var_os("CARGO_TARGET_DIR")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| fmu_tests::locate::workspace_root().join("target"))
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_default()
}

fn main() {
    let runs = 11;
    let fmu = Fmu::open(CHASSIS);
    println!(
        "{} ({}), load average {}",
        fmu.library_path().display(),
        CHASSIS,
        load_average()
    );
    let vrs = outputs_of_type(&fmu, VariableType::Real);
    let mut values = vec![0.0; vrs.len()];
    let mut results = Vec::new();

    // P3 exactly as issue 6 says.
    p3_capi(&fmu, &vrs, &mut values);
    let (whole, looped): (Vec<f64>, Vec<f64>) =
        (0..runs).map(|_| p3_capi(&fmu, &vrs, &mut values)).unzip();
    results.push(summary("p3_capi_total", "s", whole));
    results.push(summary("p3_capi_steps_only", "s", looped));

    // Paired against another build: its P3 and this one's, run by turns, so that both see the
    // same moment of a machine whose speed drifts (docs/performance.md).
    if let Some(tree) = std::env::var_os("CAPI_BASELINE_TREE") {
        let baseline = Fmu::load_tree(tree.into(), CHASSIS).unwrap_or_else(|e| panic!("{e}"));
        let baseline_vrs = outputs_of_type(&baseline, VariableType::Real);
        let mut baseline_values = vec![0.0; baseline_vrs.len()];
        println!("paired with {}", baseline.library_path().display());
        let pairs = 3 * runs;
        let (mut theirs, mut ours, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
        for pair in 0..pairs {
            // Alternate which build goes first (frequency ramps, caches).
            let (before, now) = if pair % 2 == 0 {
                let before = p3_capi(&baseline, &baseline_vrs, &mut baseline_values).0;
                (before, p3_capi(&fmu, &vrs, &mut values).0)
            } else {
                let now = p3_capi(&fmu, &vrs, &mut values).0;
                (
                    p3_capi(&baseline, &baseline_vrs, &mut baseline_values).0,
                    now,
                )
            };
            theirs.push(before);
            ours.push(now);
            ratios.push(now / before);
        }
        results.push(summary("paired_p3_capi_baseline", "s", theirs));
        results.push(summary("paired_p3_capi_this_build", "s", ours));
        results.push(summary("paired_p3_ratio_this_over_baseline", "×", ratios));
    }

    // fmi2GetReal of all outputs of the chassis, repeated after one step.
    let mut instance = fmu.instantiate("get_real");
    instance.initialize(None);
    assert_eq!(instance.do_step(0.0, STEP), Status::Ok);
    let chassis_get: Vec<f64> = (0..runs)
        .map(|_| {
            per_call(100_000, |_| {
                instance.get_real_into(&vrs, &mut values);
            })
        })
        .collect();
    results.push(summary(
        &format!("chassis_get_real_all_{}", vrs.len()),
        "s",
        chassis_get,
    ));
    instance.free();

    // Memory per instance: heap in use after instantiate + initialize, minus before.
    let before = heap_in_use();
    let mut instances: Vec<Instance> = (0..20)
        .map(|i| {
            let mut instance = fmu.instantiate(&format!("memory{i}"));
            instance.initialize(None);
            instance
        })
        .collect();
    let per_instance = (heap_in_use().saturating_sub(before)) as f64 / instances.len() as f64;
    for instance in &mut instances {
        instance.free();
    }
    let static_size = std::mem::size_of::<
        fmu::fmi2::instance::Instance<fmu::fmus::forestry_chassis::ForestryChassis>,
    >();
    println!(
        "memory per ForestryChassis instance: {:.0} B of heap in use after initialization \
         (size_of of the shell's instance: {static_size} B; importer-side log buffers included)",
        per_instance
    );

    // The shell's own cost: the probe, one addition per step.
    let probe = fmu_tests::robust::open_probe();
    let probe_outputs = outputs_of_type(&probe, VariableType::Real);
    let mut probe_values = vec![0.0; probe_outputs.len()];
    let mut instance = probe.instantiate("shell");
    instance.initialize(None);
    let mut time = 0.0;
    let shell_step: Vec<f64> = (0..runs)
        .map(|_| {
            per_call(200_000, |_| {
                let status = instance.do_step(time, 0.001);
                debug_assert_eq!(status, Status::Ok);
                time += 0.001;
            })
        })
        .collect();
    results.push(summary("shell_do_step_probe", "s", shell_step));
    let probe_get: Vec<f64> = (0..runs)
        .map(|_| {
            per_call(200_000, |_| {
                instance.get_real_into(&probe_outputs, &mut probe_values);
            })
        })
        .collect();
    results.push(summary(
        &format!("shell_get_real_all_probe_{}", probe_outputs.len()),
        "s",
        probe_get,
    ));
    instance.free();

    // One 1000 s fmi2DoStep of every FMU of the suite (tests/tests/robust_steps.rs checks its
    // outcome, not its time), and the probe's refusal of a step over the 1e8 sub-step limit.
    for subject in fmu_tests::robust::SUBJECTS {
        let subject_fmu = subject.open();
        let long_step: Vec<f64> = (0..3)
            .map(|_| {
                let mut instance = subject_fmu.instantiate("long step");
                instance.initialize(None);
                let start = Instant::now();
                let status = instance.do_step(0.0, 1000.0);
                let wall = start.elapsed().as_secs_f64();
                debug_assert!(status != Status::Fatal);
                instance.free();
                wall
            })
            .collect();
        results.push(summary(
            &format!("do_step_1000_s_{}", subject.name()),
            "s",
            long_step,
        ));
    }
    let refusal: Vec<f64> = (0..runs)
        .map(|_| {
            let mut instance = probe.instantiate("refusal");
            let vr = instance.vr("solver.maxStep");
            instance.set_real(&[vr], &[1e-6]);
            instance.initialize(None);
            let start = Instant::now();
            let status = instance.do_step(0.0, 1000.0);
            let wall = start.elapsed().as_secs_f64();
            debug_assert_eq!(status, Status::Error);
            instance.free();
            wall
        })
        .collect();
    results.push(summary(
        "do_step_refused_over_sub_step_limit_probe",
        "s",
        refusal,
    ));

    // N instances on N threads, each running P3.
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let one: Vec<f64> = (0..runs / 2 + 1)
        .map(|_| p3_capi(&fmu, &vrs, &mut values).0)
        .collect();
    let one = summary("p3_one_thread", "s", one).median;
    let mut scaling = Vec::new();
    for _ in 0..runs / 2 + 1 {
        let start = Instant::now();
        std::thread::scope(|scope| {
            for _ in 0..threads {
                let fmu = Arc::clone(&fmu);
                let vrs = vrs.clone();
                scope.spawn(move || {
                    let mut values = vec![0.0; vrs.len()];
                    p3_capi(&fmu, &vrs, &mut values)
                });
            }
        });
        let wall = start.elapsed().as_secs_f64();
        scaling.push(threads as f64 * one / wall);
    }
    results.push(summary(
        &format!("throughput_{threads}_threads_in_single_thread_units"),
        "×",
        scaling,
    ));

    let mut json = format!(
        "{{\n  \"bench\": \"tests/benches/capi.rs\",\n  \"library\": \"{}\",\n  \"load_average\": \"{}\",\n  \"real_outputs\": {},\n  \"heap_per_instance_bytes\": {:.0},\n  \"size_of_shell_instance_bytes\": {},\n  \"results\": {{\n",
        fmu.library_path().display(),
        load_average(),
        vrs.len(),
        per_instance,
        static_size
    );
    for (index, r) in results.iter().enumerate() {
        let show = |v: f64| {
            if r.unit == "s" {
                if v >= 1e-3 {
                    format!("{:.3} ms", v * 1e3)
                } else if v >= 1e-6 {
                    format!("{:.3} µs", v * 1e6)
                } else {
                    format!("{:.1} ns", v * 1e9)
                }
            } else {
                format!("{v:.3}{}", r.unit)
            }
        };
        println!(
            "{:<46} median {:>11}  min {:>11}  max {:>11}  ({} runs)",
            r.name,
            show(r.median),
            show(r.min),
            show(r.max),
            r.runs
        );
        json.push_str(&format!(
            "    \"{}\": {{ \"unit\": \"{}\", \"median\": {:e}, \"min\": {:e}, \"max\": {:e}, \"runs\": {} }}{}\n",
            r.name,
            r.unit,
            r.median,
            r.min,
            r.max,
            r.runs,
            if index + 1 < results.len() { "," } else { "" }
        ));
    }
    json.push_str("  }\n}\n");
    let dir = target_dir().join("bench");
    let path = dir.join("capi.json");
    match std::fs::create_dir_all(&dir).and_then(|()| std::fs::write(&path, json)) {
        Ok(()) => println!("wrote {}", path.display()),
        Err(error) => eprintln!("cannot write {}: {error}", path.display()),
    }
}

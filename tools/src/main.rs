//! `cargo run --release -p tools -- <command>`: build and package the FMUs, print their docs,
//! reproduce the paper, simulate one experiment.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use tools::cargo;
use tools::describe::FmuDescription;
use tools::docs::{html, markdown};
use tools::fmus::{self, FmuEntry, FMUS};
use tools::package;
use tools::platforms::{self, Platform};
use tools::readme;
use tools::reproduce;
use tools::scenarios;
use tools::simulate::{self, Experiment, Fmu, Hooks, StartValue};
use tools::toolchain::{self, LinuxBuild};

#[derive(Parser)]
#[command(about = "Build, package and document the FMUs of this project; reproduce the paper")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Build the FMU libraries in release mode and write target/fmu/<modelIdentifier>.fmu
    /// (plus the unpacked tree target/fmu/<modelIdentifier>/).
    Build {
        /// The binaries/ folders to build, comma separated [default: linux64,win64,aarch64-linux].
        /// linux64 is built with cargo-zigbuild for glibc 2.17 (plain cargo if it is missing, with
        /// a warning); win64 needs Debian's Rust with std's sources and mingw-w64; aarch64-linux
        /// the same Debian Rust with cargo-zigbuild and zig.
        #[arg(long, value_delimiter = ',', value_parser = Platform::parse, value_name = "A,B")]
        platforms: Vec<Platform>,
    },
    /// Write target/fmu/ClosedLoopChassis.ssp (SSP 1.0: ForestryChassis + LevelingController
    /// wired by name) from the packaged FMUs, read it back and check it.
    Ssp,
    /// Print the generated documentation of one FMU (default: every packaged FMU).
    Docs {
        /// The variable tables as Markdown (the page docs/variables.md).
        #[arg(long, conflicts_with = "html")]
        markdown: bool,
        /// The whole documentation/index.html page.
        #[arg(long)]
        html: bool,
        /// Write docs/variables.md (every FMU's table) instead of printing.
        #[arg(long, requires = "markdown", conflicts_with = "fmu")]
        write: bool,
        /// The modelIdentifier, e.g. LuffingWheelLeg.
        #[arg(long)]
        fmu: Option<String>,
    },
    /// Build the FMUs, run the scenarios of MODEL.md §7.6 through ForestryChassis and write one CSV
    /// per run, the figures fig6_*.png, fig7_*.png, fig9_*.png and REPORT.md.
    Reproduce {
        /// Output folder [default: target/reproduce/ in cargo's target directory].
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Scenarios run in parallel [default: the number of CPUs].
        #[arg(long)]
        threads: Option<usize>,
        /// Use the FMUs already in target/fmu/ instead of building them first.
        #[arg(long)]
        no_build: bool,
    },
    /// Simulate one experiment and write every communication point as CSV (time, then the outputs).
    Simulate {
        /// A start value, by the variable's type: a number, true/false, or an enumeration item
        /// (e.g. legs.mode=scheduleWheel). Repeat for more.
        #[arg(long = "set", value_name = "NAME=VALUE")]
        set: Vec<String>,
        /// Start from the start values of a `reproduce` scenario (P1 … V3); --set values follow.
        #[arg(long, value_name = "ID")]
        scenario: Option<String>,
        /// Variables to record, comma separated [default: every output].
        #[arg(long, value_delimiter = ',', value_name = "A,B,C")]
        outputs: Vec<String>,
        /// Start time in s [default: the FMU's DefaultExperiment].
        #[arg(long)]
        start: Option<f64>,
        /// Stop time in s [default: the FMU's DefaultExperiment].
        #[arg(long)]
        stop: Option<f64>,
        /// Communication step = output interval in s [default: the FMU's DefaultExperiment].
        #[arg(long)]
        step: Option<f64>,
        /// CSV file to write [default: standard output].
        #[arg(long, value_name = "FILE.csv")]
        out: Option<PathBuf>,
        /// The FMU: a model identifier of this project (built if missing) or the path of an
        /// unpacked FMU folder.
        #[arg(long, default_value = "ForestryChassis")]
        fmu: String,
    },
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Build { platforms } => build(if platforms.is_empty() {
            Platforms::Default
        } else {
            Platforms::Exactly(platforms)
        }),
        Command::Ssp => tools::cargo::workspace()
            .and_then(|w| tools::ssp::write_closed_loop(&w.fmu_dir()))
            .map(|summary| println!("{summary}")),
        Command::Docs {
            markdown,
            html,
            write,
            fmu,
        } => {
            if write {
                write_variables_page()
            } else {
                docs(fmu.as_deref(), markdown || !html)
            }
        }
        Command::Reproduce {
            out,
            threads,
            no_build,
        } => run_reproduce(out, threads, no_build),
        Command::Simulate {
            set,
            scenario,
            outputs,
            start,
            stop,
            step,
            out,
            fmu,
        } => run_simulate(SimulateArgs {
            set,
            scenario,
            outputs,
            start,
            stop,
            step,
            out,
            fmu,
        }),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}

fn describe(entry: &FmuEntry) -> Option<Result<FmuDescription, String>> {
    let description = entry.describe?();
    Some(description.and_then(|d| {
        if d.info.model_identifier == entry.model_identifier {
            Ok(d)
        } else {
            Err(format!(
                "the FMU table says modelIdentifier {} for package {}, the adapter says {}",
                entry.model_identifier, entry.package, d.info.model_identifier
            ))
        }
    }))
}

/// Which platforms a build is for.
enum Platforms {
    /// `tools build` without `--platforms`: [`Platform::DEFAULT`], every toolchain required.
    Default,
    /// `--platforms`: these, every toolchain required.
    Exactly(Vec<Platform>),
    /// The build that `reproduce` and `simulate` start: they load linux64 only, so the other
    /// default platforms are built where their toolchain is present and skipped with a note
    /// where it is not.
    Available,
}

fn build(platforms: Platforms) -> Result<(), String> {
    let workspace = cargo::workspace()?;
    let (requested, required) = match platforms {
        Platforms::Default => (Platform::DEFAULT.to_vec(), true),
        Platforms::Exactly(list) => (list, true),
        Platforms::Available => (Platform::DEFAULT.to_vec(), false),
    };
    let mut chosen: Vec<Platform> = Vec::new();
    for platform in requested {
        if !chosen.contains(&platform) {
            chosen.push(platform);
        }
    }
    chosen.sort();
    // Check every toolchain before building anything.
    let mut cross = Vec::new();
    for &platform in chosen.iter().filter(|p| **p != Platform::Linux64) {
        match toolchain::build_std_toolchain(&workspace, platform) {
            Ok(found) => cross.push((platform, found)),
            Err(missing) if required => return Err(missing),
            Err(missing) => eprintln!("note: {platform} not built: {missing}"),
        }
    }
    let built_platforms: Vec<Platform> = chosen
        .iter()
        .copied()
        .filter(|p| *p == Platform::Linux64 || cross.iter().any(|c| c.0 == *p))
        .collect();
    let (members, pending): (Vec<&FmuEntry>, Vec<&FmuEntry>) =
        FMUS.iter().partition(|e| workspace.has_member(e.package));
    for entry in pending {
        println!(
            "{}: package {} is not a workspace member yet; skipped",
            entry.model_identifier, entry.package
        );
    }
    let packages: Vec<&str> = members.iter().map(|e| e.package).collect();
    if packages.is_empty() {
        return Err("none of the FMU packages is a workspace member".to_owned());
    }
    let mut outputs: Vec<(Platform, std::path::PathBuf)> = Vec::new();
    if built_platforms.contains(&Platform::Linux64) {
        let how = toolchain::linux_build(&workspace);
        if let LinuxBuild::PlainCargo(why) = &how {
            eprintln!(
                "WARNING: {why}.\nBuilding linux64 with plain cargo instead: those .so files need \
                 this host's glibc (or newer), not glibc {}, and the glibc test fails on them.",
                toolchain::GLIBC_BASELINE
            );
        }
        let started = std::time::Instant::now();
        let built = toolchain::build_linux64(&workspace, &packages, &how)?;
        eprintln!("linux64 built in {:.0} s", started.elapsed().as_secs_f64());
        outputs.push((Platform::Linux64, built.dir));
    }
    for (platform, found) in &cross {
        let started = std::time::Instant::now();
        let built = toolchain::build_with_std(&workspace, &packages, *platform, found)?;
        eprintln!(
            "{platform} built in {:.0} s",
            started.elapsed().as_secs_f64()
        );
        outputs.push((*platform, built.dir));
    }
    outputs.sort();
    let fmu_dir = workspace.fmu_dir();
    let mut built = 0;
    for entry in members {
        let Some(description) = describe(entry) else {
            println!(
                "{}: package {} built; not packaged (its adapter is not written yet)",
                entry.model_identifier, entry.package
            );
            continue;
        };
        let description = description?;
        let libraries: Vec<(Platform, std::path::PathBuf)> = outputs
            .iter()
            .map(|(platform, dir)| {
                (
                    *platform,
                    dir.join(platform.cdylib_file(&entry.crate_name())),
                )
            })
            .collect();
        let resources = package::resource_files(&workspace.root.join("fmu").join(entry.package))?;
        let packaged = package::package(&fmu_dir, &description, &libraries, resources)?;
        let shown = |p: &std::path::Path| {
            p.strip_prefix(&workspace.root)
                .unwrap_or(p)
                .display()
                .to_string()
        };
        println!(
            "{}: {} ({} bytes)\n  GUID {}\n  {} variables\n  binaries: {}\n  unpacked in {}/",
            entry.model_identifier,
            shown(&packaged.archive),
            packaged.archive_size,
            description.guid,
            description.variables.len(),
            platforms::list(&built_platforms),
            shown(&packaged.tree),
        );
        built += 1;
    }
    if built == 0 {
        return Err("no FMU was packaged".to_owned());
    }
    Ok(())
}

fn write_variables_page() -> Result<(), String> {
    let path = cargo::workspace()?.root.join(readme::VARIABLES_PAGE);
    let descriptions = FMUS
        .iter()
        .filter_map(describe)
        .collect::<Result<Vec<_>, _>>()?;
    std::fs::write(&path, readme::variables_page(&descriptions))
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    println!("wrote {} ({} FMUs)", path.display(), descriptions.len());
    Ok(())
}

fn selected(fmu: Option<&str>) -> Result<Vec<&'static FmuEntry>, String> {
    Ok(match fmu {
        Some(id) => vec![fmus::find(id).ok_or_else(|| {
            let known: Vec<&str> = FMUS.iter().map(|e| e.model_identifier).collect();
            format!("unknown FMU {id}; known: {}", known.join(", "))
        })?],
        None => FMUS.iter().collect(),
    })
}

fn docs(fmu: Option<&str>, as_markdown: bool) -> Result<(), String> {
    for entry in selected(fmu)? {
        let Some(description) = describe(entry) else {
            if fmu.is_some() {
                return Err(format!(
                    "{} has no adapter yet, so no documentation",
                    entry.model_identifier
                ));
            }
            continue;
        };
        let description = description?;
        if as_markdown {
            print!("{}", markdown::variable_table(&description));
        } else {
            print!("{}", html::page(&description, &Platform::DEFAULT));
        }
    }
    Ok(())
}

fn run_reproduce(
    out: Option<PathBuf>,
    threads: Option<usize>,
    no_build: bool,
) -> Result<(), String> {
    if !no_build {
        build(Platforms::Available)?;
    }
    let workspace = cargo::workspace()?;
    let out = out.unwrap_or_else(|| workspace.target_dir.join("reproduce"));
    let threads = threads.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(2, std::num::NonZeroUsize::get)
    });
    eprintln!(
        "running {} scenarios on {threads} thread(s)",
        scenarios::scenarios().len()
    );
    let outcome = reproduce::reproduce(&workspace.fmu_dir(), &out, threads)?;
    for run in &outcome.runs {
        println!(
            "{}: peak joint pitch {:.2} deg, front rise {:.0}..{:.0} mm, rear rise {:.0}..{:.0} mm, crossed: {} ({:.2} s)",
            run.scenario.id,
            run.metrics.peak_joint_pitch,
            run.metrics.front_rise.0,
            run.metrics.front_rise.1,
            run.metrics.rear_rise.0,
            run.metrics.rear_rise.1,
            run.metrics.crossed,
            run.wall_time.as_secs_f64()
        );
    }
    let shown = |p: &Path| {
        p.strip_prefix(&workspace.root)
            .unwrap_or(p)
            .display()
            .to_string()
    };
    println!(
        "wrote {} CSV files, {} figures and {} into {}/ in {:.1} s",
        outcome.csv_files.len(),
        outcome.figures.len(),
        shown(&outcome.report),
        shown(&out),
        outcome.wall_time.as_secs_f64()
    );
    Ok(())
}

struct SimulateArgs {
    set: Vec<String>,
    scenario: Option<String>,
    outputs: Vec<String>,
    start: Option<f64>,
    stop: Option<f64>,
    step: Option<f64>,
    out: Option<PathBuf>,
    fmu: String,
}

/// The unpacked FMU folder: a path as given, or target/fmu/<modelIdentifier>/ (built if missing).
fn fmu_folder(fmu: &str) -> Result<PathBuf, String> {
    let path = Path::new(fmu);
    if path.join("modelDescription.xml").is_file() {
        return Ok(path.to_owned());
    }
    if fmus::find(fmu).is_none() {
        let known: Vec<&str> = FMUS.iter().map(|e| e.model_identifier).collect();
        return Err(format!(
            "--fmu {fmu}: neither an unpacked FMU folder (with modelDescription.xml) nor one of {}",
            known.join(", ")
        ));
    }
    let folder = cargo::workspace()?.fmu_dir().join(fmu);
    if !folder.join("modelDescription.xml").is_file() {
        eprintln!("{} is not built yet: building the FMUs", folder.display());
        build(Platforms::Available)?;
    }
    Ok(folder)
}

fn run_simulate(args: SimulateArgs) -> Result<(), String> {
    let fmu = Fmu::open(&fmu_folder(&args.fmu)?)?;
    let scenario = match &args.scenario {
        Some(id) => Some(scenarios::find(id).ok_or_else(|| {
            let known: Vec<&str> = scenarios::scenarios().iter().map(|s| s.id).collect();
            format!("--scenario {id}: unknown; known: {}", known.join(", "))
        })?),
        None => None,
    };
    let mut start_values: Vec<(String, StartValue)> = scenario
        .as_ref()
        .map(|s| s.start_values.clone())
        .unwrap_or_default();
    // A closed-loop scenario brings its controller.
    let controller = match scenario.and_then(|s| s.controller) {
        Some(factory) => Some(factory()?),
        None => None,
    };
    for assignment in &args.set {
        let (name, value) = assignment
            .split_once('=')
            .ok_or_else(|| format!("--set {assignment}: expected NAME=VALUE"))?;
        start_values.push((name.trim().to_owned(), StartValue::from(value)));
    }
    let (start, stop, step) = fmu.default_experiment();
    let experiment = Experiment {
        start_time: args.start.unwrap_or(start),
        stop_time: args.stop.unwrap_or(stop),
        output_interval: args.step.unwrap_or(step),
        start_values,
        outputs: args.outputs,
    };
    let hooks = Hooks {
        controller,
        ..Hooks::stderr()
    };
    let trajectory = simulate::run(&fmu, &experiment, hooks)?;
    match &args.out {
        Some(path) => {
            tools::csv::write(path, &trajectory)?;
            eprintln!(
                "wrote {}: {} rows of {} columns (t = {} .. {} s)",
                path.display(),
                trajectory.len(),
                trajectory.names.len(),
                experiment.start_time,
                trajectory
                    .time()
                    .last()
                    .copied()
                    .unwrap_or(experiment.start_time)
            );
        }
        None => print!("{}", tools::csv::to_csv(&trajectory)),
    }
    Ok(())
}

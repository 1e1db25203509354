//! The command line: clap definitions and one small function per command.

use clap::{Args, Parser, Subcommand};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::plan::{self, JobKind};
use crate::run::shard::Stage;
use crate::run::{self, RunOptions};
use crate::store::checkpoint::JobState;
use crate::study;

/// Non-stationary random vibration of a train crossing a bridge.
///
/// Reads declarative study files (YAML), computes the evolutionary PSD, the
/// time-varying mean and standard deviation and μ ± κσ bounds of vehicle,
/// bridge and contact-force responses under random track irregularity, and
/// writes tidy Parquet files plus a provenance manifest. Interrupted runs
/// resume where they stopped.
#[derive(Debug, Parser)]
#[command(name = "vbi-study", version, about, long_about = None)]
#[command(
    after_help = "Exit codes: 0 success, 2 bad input, 3 solver failure, 4 file I/O failure, \
5 output folder busy, 6 compare found a mismatch, 130 interrupted (run again to resume)."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run studies: compute every unfinished job and write the results.
    Run(RunArgs),
    /// Assemble the results of a sharded run (`run --shard`): checks that every
    /// job has a result, then writes the Parquet files and manifests.
    Merge(MergeArgs),
    /// Write (and with --submit, submit) Slurm job-array scripts for a sharded run.
    Slurm(SlurmArgs),
    /// Check study files (format and physics) without computing anything.
    Validate(StudyArgs),
    /// Show the job graph: cases, jobs, what is already done and why a job would re-run.
    Plan(StudyArgs),
    /// Show what an output folder holds and whether its files are intact.
    Status {
        /// The output folder of earlier runs.
        #[arg(default_value = "outputs")]
        dir: PathBuf,
    },
    /// Check spectral σ and μ against the Monte Carlo runs of the same cases.
    Compare {
        /// The output folder of earlier runs (cases with a `monte_carlo` block).
        #[arg(default_value = "outputs")]
        dir: PathBuf,
        /// Number of evenly spaced times compared per output.
        #[arg(long, default_value_t = 8)]
        times: usize,
    },
    /// Draw figures from an output folder's files into `DIR/<study>/plots/` (PNG and/or SVG).
    Plot {
        /// The output folder of earlier runs.
        #[arg(default_value = "outputs")]
        dir: PathBuf,
        /// Image formats, comma-separated: png, svg.
        #[arg(long, value_delimiter = ',', default_value = "png")]
        format: Vec<PlotFormat>,
        /// Times of the EPSD slices, s, comma-separated [default: 4 evenly spaced].
        #[arg(long, value_delimiter = ',', value_name = "T")]
        times: Vec<f64>,
    },
    /// Write a self-contained HTML summary per study: `DIR/<study>/report.html`.
    Report {
        /// The output folder of earlier runs.
        #[arg(default_value = "outputs")]
        dir: PathBuf,
    },
    /// Print the JSON Schema of study files (for editors: see the first line of the shipped studies).
    Schema,
    /// List the vehicle library: preset names for `train: [{preset: …}]`, what they are,
    /// their main parameters and where the numbers come from.
    Vehicles,
}

/// Image formats of `plot`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlotFormat {
    Png,
    Svg,
}

#[derive(Debug, Args)]
pub struct StudyArgs {
    /// Study files (YAML).
    #[arg(required = true)]
    pub studies: Vec<PathBuf>,
    /// Output folder; each study writes to `DIR/<name>/`.
    #[arg(long, default_value = "outputs", value_name = "DIR")]
    pub out: PathBuf,
    /// Accept sweeps of more than 10 000 cases.
    #[arg(long)]
    pub yes: bool,
}

#[derive(Debug, Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub common: StudyArgs,
    /// Worker threads [default: $SLURM_CPUS_PER_TASK, else all cores].
    #[arg(long, short = 'j', value_name = "N")]
    pub jobs: Option<usize>,
    /// Recompute every job, even those finished by an earlier run.
    #[arg(long)]
    pub force: bool,
    /// No progress bars and no summary (warnings and errors still go to stderr).
    #[arg(long, short)]
    pub quiet: bool,
    /// Run only shard I of N of the job graph (0-based, balanced by estimated
    /// cost), or `slurm`: the shard of this Slurm array task. Writes job
    /// results only; `vbi-study merge` assembles them.
    #[arg(long, value_name = "I/N|slurm")]
    pub shard: Option<String>,
    /// With --shard: the stage whose jobs run (Monte Carlo batches need
    /// every shard's spectral jobs first).
    #[arg(long, value_enum, requires = "shard", default_value = "all")]
    pub stage: Stage,
}

#[derive(Debug, Args)]
pub struct MergeArgs {
    #[command(flatten)]
    pub common: StudyArgs,
    /// Worker threads [default: $SLURM_CPUS_PER_TASK, else all cores].
    #[arg(long, short = 'j', value_name = "N")]
    pub jobs: Option<usize>,
    /// No summary.
    #[arg(long, short)]
    pub quiet: bool,
}

#[derive(Debug, Args)]
pub struct SlurmArgs {
    #[command(flatten)]
    pub common: StudyArgs,
    /// Array tasks per stage (each runs 1/N of the stage's jobs).
    #[arg(long, default_value_t = 10, value_name = "N")]
    pub shards: usize,
    /// CPUs of each task (its thread count).
    #[arg(long, default_value_t = 1, value_name = "C")]
    pub cpus_per_task: usize,
    /// Slurm partition (default: the cluster's default partition).
    #[arg(long, value_name = "P")]
    pub partition: Option<String>,
    /// Time limit of each task, in Slurm's format (e.g. 02:00:00).
    #[arg(long, value_name = "T")]
    pub time: Option<String>,
    /// At most K tasks of an array at once (`--array=…%K`).
    #[arg(long, value_name = "K")]
    pub max_running: Option<usize>,
    /// A shell line run before the program in every job, e.g. "module load gcc" (repeatable).
    #[arg(long, value_name = "LINE")]
    pub setup: Vec<String>,
    /// Submit the scripts with sbatch (else only write them).
    #[arg(long)]
    pub submit: bool,
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run(a) => cmd_run(a),
        Command::Merge(a) => cmd_merge(a),
        Command::Slurm(a) => cmd_slurm(a),
        Command::Validate(a) => cmd_validate(a),
        Command::Plan(a) => cmd_plan(a),
        Command::Status { dir } => crate::store::status::show(&dir),
        Command::Compare { dir, times } => cmd_compare(&dir, times),
        Command::Plot { dir, format, times } => cmd_plot(&dir, &format, times),
        Command::Report { dir } => {
            for p in crate::report::report_dir(&dir)? {
                println!("{}", p.display());
            }
            Ok(())
        }
        Command::Schema => {
            println!("{}", study::schema_json());
            Ok(())
        }
        Command::Vehicles => {
            print!("{}", vehicles_text());
            Ok(())
        }
    }
}

/// The `vehicles` listing: one block per preset.
fn vehicles_text() -> String {
    let mut s = String::new();
    for p in crate::model::library::presets() {
        let v = p.vehicle();
        let mass: f64 = v
            .dofs
            .iter()
            .filter(|d| d.translational)
            .map(|d| d.inertia)
            .sum();
        s += &format!(
            "{}\n  {}\n  {} DOFs, {} wheelsets, {:.1} t, wheelbase {} m; contact k_c = {:e} N/m, c_c = {:e} N·s/m\n  source: {}\n\n",
            p.name,
            p.title,
            v.n_dofs(),
            v.wheelsets.len(),
            mass / 1000.0,
            v.wheelbase(),
            p.contact.stiffness,
            p.contact.damping,
            p.source
        );
    }
    s
}

fn cmd_run(a: RunArgs) -> Result<()> {
    if a.jobs == Some(0) {
        return Err(Error::Usage("--jobs must be at least 1".into()));
    }
    run::interrupt::install();
    if let Some(spec) = &a.shard {
        return cmd_run_shard(&a, spec);
    }
    let opts = RunOptions {
        out: a.common.out.clone(),
        threads: a.jobs.unwrap_or_else(run::default_threads),
        force: a.force,
        quiet: a.quiet,
        yes: a.common.yes,
        merge: false,
    };
    let s = run::run(&a.common.studies, &opts)?;
    if !a.quiet {
        eprintln!(
            "done: {} stud{}, {} case{}, {} jobs ({} run, {} already done) in {:.2} s on {} thread{}",
            s.studies,
            if s.studies == 1 { "y" } else { "ies" },
            s.cases,
            if s.cases == 1 { "" } else { "s" },
            s.jobs_total,
            s.jobs_run,
            s.jobs_skipped,
            s.seconds,
            opts.threads,
            if opts.threads == 1 { "" } else { "s" }
        );
        for d in &s.study_dirs {
            eprintln!("results: {}", d.display());
        }
        for c in &s.checks {
            print!("{c}");
        }
    }
    Ok(())
}

fn cmd_run_shard(a: &RunArgs, spec: &str) -> Result<()> {
    let shard = run::shard::parse(spec, |k| std::env::var(k).ok())?;
    let opts = run::sharded::ShardOptions {
        out: a.common.out.clone(),
        threads: a.jobs.unwrap_or_else(run::default_threads),
        force: a.force,
        quiet: a.quiet,
        yes: a.common.yes,
        shard,
        stage: a.stage,
    };
    let s = run::sharded::run_shard(&a.common.studies, &opts)?;
    if !a.quiet {
        eprintln!(
            "shard {shard} ({} stage): {} of the graph's {} jobs ({} run, {} already done) in {:.2} s on {} thread{}",
            opts.stage.name(),
            s.jobs_shard,
            s.jobs_graph,
            s.jobs_run,
            s.jobs_skipped,
            s.seconds,
            opts.threads,
            if opts.threads == 1 { "" } else { "s" }
        );
        eprintln!(
            "when every shard has finished: vbi-study merge {} --out {}",
            a.common
                .studies
                .iter()
                .map(|p| crate::slurm::shell_quote(&p.display().to_string()))
                .collect::<Vec<_>>()
                .join(" "),
            crate::slurm::shell_quote(&a.common.out.display().to_string())
        );
    }
    Ok(())
}

fn cmd_merge(a: MergeArgs) -> Result<()> {
    if a.jobs == Some(0) {
        return Err(Error::Usage("--jobs must be at least 1".into()));
    }
    if !a.common.out.join(".vbi").join("jobs").is_dir() {
        return Err(Error::Usage(format!(
            "{} holds no job results: run the shards first (`vbi-study run STUDY --out {} --shard I/N`, or `vbi-study slurm`)",
            a.common.out.display(),
            a.common.out.display()
        )));
    }
    let opts = RunOptions {
        out: a.common.out.clone(),
        threads: a.jobs.unwrap_or_else(run::default_threads),
        force: false,
        quiet: true,
        yes: a.common.yes,
        merge: true,
    };
    let s = run::run(&a.common.studies, &opts)?;
    if !a.quiet {
        eprintln!(
            "merged: {} stud{}, {} case{}, {} jobs in {:.2} s",
            s.studies,
            if s.studies == 1 { "y" } else { "ies" },
            s.cases,
            if s.cases == 1 { "" } else { "s" },
            s.jobs_total,
            s.seconds
        );
        for d in &s.study_dirs {
            eprintln!("results: {}", d.display());
        }
    }
    Ok(())
}

fn cmd_slurm(a: SlurmArgs) -> Result<()> {
    let o = crate::slurm::SlurmOptions {
        studies: a.common.studies.clone(),
        out: a.common.out.clone(),
        shards: a.shards,
        cpus_per_task: a.cpus_per_task,
        partition: a.partition,
        time: a.time,
        max_running: a.max_running,
        setup: a.setup,
        yes: a.common.yes,
    };
    crate::slurm::check(&o)?;
    // Bad studies fail here, not in a thousand array tasks.
    let loaded = run::load_all(&a.common.studies, a.common.yes)?;
    let plan = plan::build(loaded);
    let spectral = plan
        .jobs
        .iter()
        .filter(|j| run::shard::in_stage(&j.kind, Stage::Spectral))
        .count();
    let mc = plan.jobs.len() - spectral;
    if a.shards > spectral {
        eprintln!(
            "warning: {} shards for {spectral} spectral jobs: some tasks will have nothing to do",
            a.shards
        );
    }
    let program =
        std::env::current_exe().map_err(|e| Error::io("finding the path of this program", e))?;
    let cwd = std::env::current_dir().map_err(|e| Error::io("reading the current folder", e))?;
    let scripts = crate::slurm::scripts(&o, &program, &cwd, mc > 0);
    let dir = a.common.out.join("slurm");
    std::fs::create_dir_all(dir.join("logs"))
        .map_err(|e| Error::io(format!("creating {}", dir.display()), e))?;
    let staging = crate::store::Staging::new(a.common.out.join(".vbi").join("slurm-staging"))?;
    for s in &scripts {
        let path = dir.join(s.name);
        staging.write(&path, s.text.as_bytes())?;
        if s.name == "submit.sh" {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755))
                .map_err(|e| Error::io(format!("making {} executable", path.display()), e))?;
        }
    }
    println!(
        "wrote {} ({} jobs: {spectral} spectral{}, in {} shards of {} CPU{})",
        scripts
            .iter()
            .map(|s| dir.join(s.name).display().to_string())
            .collect::<Vec<_>>()
            .join(", "),
        plan.jobs.len(),
        if mc > 0 {
            format!(", {mc} Monte Carlo")
        } else {
            String::new()
        },
        a.shards,
        a.cpus_per_task,
        if a.cpus_per_task == 1 { "" } else { "s" }
    );
    if a.submit {
        let ids = crate::slurm::submit(&dir, &scripts)?;
        println!(
            "submitted: {}",
            ids.iter()
                .map(|(k, v)| format!("{k}={v}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
    } else {
        println!("submit with: {}", dir.join("submit.sh").display());
    }
    Ok(())
}

fn cmd_validate(a: StudyArgs) -> Result<()> {
    let loaded = run::load_all(&a.studies, a.yes)?;
    for (s, cases) in &loaded {
        let resolved: Vec<String> = cases
            .iter()
            .filter(|c| !c.doc.is_deterministic())
            .flat_map(|c| crate::case::resolve(&c.doc).warnings)
            .collect();
        let mut warnings: Vec<&String> = s
            .warnings
            .iter()
            .chain(cases.iter().flat_map(|c| &c.warnings))
            .chain(&resolved)
            .collect();
        warnings.sort();
        warnings.dedup();
        for w in &warnings {
            eprintln!("warning: {w}");
        }
        println!(
            "{}: ok — study `{}`, {} case{}, {} warning{}",
            s.path.display(),
            s.doc.name,
            cases.len(),
            if cases.len() == 1 { "" } else { "s" },
            warnings.len(),
            if warnings.len() == 1 { "" } else { "s" }
        );
    }
    Ok(())
}

fn cmd_plan(a: StudyArgs) -> Result<()> {
    let loaded = run::load_all(&a.studies, a.yes)?;
    let plan = plan::build(loaded);
    let reader = run::reader_of(&a.out);
    let records = reader.records();
    // A job of the same study, case position and chunk run before: the
    // closest earlier version of a job whose key is new.
    let slot = |kind: &str, labels: &serde_json::Value| {
        format!(
            "{kind}|{}|{}|{}",
            labels["study"], labels["slot"], labels["chunk"]
        )
    };
    let by_slot: HashMap<String, &crate::store::JobRecord> = records
        .iter()
        .map(|r| (slot(&r.kind, &r.labels), r))
        .collect();
    let (todo, _) = run::pending(&plan, &reader, false);
    println!(
        "{} stud{}, {} jobs in the graph, {} to run, {} done (output folder {})",
        plan.studies.len(),
        if plan.studies.len() == 1 { "y" } else { "ies" },
        plan.jobs.len(),
        todo.len(),
        plan.jobs.len() - todo.len(),
        a.out.display()
    );
    for (si, sp) in plan.studies.iter().enumerate() {
        println!(
            "\nstudy {} ({}): {} case(s)",
            sp.study.doc.name,
            sp.study.path.display(),
            sp.cases.len()
        );
        for (ci, cp) in sp.cases.iter().enumerate() {
            if let Some(h) = &cp.history {
                let job = &plan.jobs[cp.mean];
                let status = match reader.state(&job.key) {
                    JobState::Done(_) => "done",
                    _ => "will run",
                };
                println!(
                    "  case {}: deterministic history, {} DOFs, {} output times × {} substeps: {status}",
                    cp.case.id,
                    h.n_dofs(),
                    h.grid().len(),
                    h.substeps()
                );
                continue;
            }
            let r = cp.spectral();
            println!(
                "  case {}: {} DOFs, {} output times × {} substeps, {} frequencies in {} chunks",
                cp.case.id,
                r.system.n_dofs(),
                r.schedule.grid.len(),
                r.schedule.substeps,
                r.freqs.len(),
                cp.frf.len()
            );
            // (group, index within the group, description, status)
            let mut lines: Vec<(&str, usize, String, String)> = Vec::new();
            for &j in std::iter::once(&cp.mean).chain(&cp.frf).chain(&cp.mc) {
                let job = &plan.jobs[j];
                let (group, index, what) = match &job.kind {
                    JobKind::Mean => ("mean", 0, "mean".to_string()),
                    JobKind::History => ("history", 0, "history".to_string()),
                    JobKind::Frf { chunk, range } => (
                        "frf chunks",
                        *chunk,
                        format!(
                            "frf chunk {chunk} ({:.3}–{:.3} Hz)",
                            r.freqs.hz[range.start],
                            r.freqs.hz[range.end - 1]
                        ),
                    ),
                    JobKind::MonteCarlo { batch, samples } => (
                        "mc batches",
                        *batch,
                        format!(
                            "mc batch {batch} (samples {}–{})",
                            samples.start,
                            samples.end - 1
                        ),
                    ),
                };
                let status = if job.owner != (si, ci) {
                    let owner = &plan.studies[job.owner.0].cases[job.owner.1];
                    format!(
                        "shared with case {} (identical job, computed once)",
                        owner.case.id
                    )
                } else {
                    match reader.state(&job.key) {
                        JobState::Done(_) => "done".to_string(),
                        JobState::Corrupt(why) => format!("will re-run: {why}"),
                        JobState::Missing => {
                            match by_slot.get(&slot(job.kind.name(), &job.labels)) {
                                Some(old) => format!(
                                    "will re-run: changed since the last run: {}",
                                    plan::changed_parts(&old.parts, &job.parts).join(", ")
                                ),
                                None => "will run: not run yet".to_string(),
                            }
                        }
                    }
                };
                lines.push((group, index, what, status));
            }
            // Consecutive jobs of a group with the same status share one line.
            let mut i = 0;
            while i < lines.len() {
                let mut k = i + 1;
                while k < lines.len() && lines[k].0 == lines[i].0 && lines[k].3 == lines[i].3 {
                    k += 1;
                }
                if k - i > 1 {
                    println!(
                        "    {} {}–{}: {}",
                        lines[i].0,
                        lines[i].1,
                        lines[k - 1].1,
                        lines[i].3
                    );
                } else {
                    println!("    {}: {}", lines[i].2, lines[i].3);
                }
                i = k;
            }
        }
    }
    Ok(())
}

fn cmd_compare(dir: &Path, times: usize) -> Result<()> {
    if times == 0 {
        return Err(Error::Usage("--times must be at least 1".into()));
    }
    let cases = crate::compare::case_dirs(dir)?;
    if cases.is_empty() {
        return Err(Error::Usage(format!(
            "{} holds no case with Monte Carlo results; add a `monte_carlo` block to a study and run it",
            dir.display()
        )));
    }
    let mut failed = Vec::new();
    for (study, case) in cases {
        let c = crate::compare::compare_case(&study, &case, times)?;
        println!("{}", crate::compare::render(&c));
        if !c.passed() {
            failed.push(format!("{}/{}", c.study, c.case));
        }
    }
    if failed.is_empty() {
        println!(
            "spectral and Monte Carlo results agree: every compared value inside its interval \
             at {:.0} % for all comparisons together",
            100.0 * crate::compare::CONFIDENCE
        );
        Ok(())
    } else {
        Err(Error::Mismatch(format!(
            "spectral results outside the Monte Carlo intervals (family-wise {:.0} %) in: {}",
            100.0 * crate::compare::CONFIDENCE,
            failed.join(", ")
        )))
    }
}

fn cmd_plot(dir: &Path, formats: &[PlotFormat], times: Vec<f64>) -> Result<()> {
    if let Some(t) = times.iter().find(|t| !t.is_finite() || **t < 0.0) {
        return Err(Error::Usage(format!(
            "--times must be times ≥ 0 s within the window, got {t}"
        )));
    }
    let opts = crate::plot::Options {
        formats: formats
            .iter()
            .map(|f| match f {
                PlotFormat::Png => crate::plot::Format::Png,
                PlotFormat::Svg => crate::plot::Format::Svg,
            })
            .collect(),
        times,
    };
    let files = crate::plot::plot_dir(dir, &opts)?;
    for f in &files {
        println!("{}", f.display());
    }
    eprintln!("{} figure file(s) written", files.len());
    Ok(())
}

//! The command line: clap definitions and one small function per command.

use clap::{Args, Parser, Subcommand};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::plot::Format;
use crate::run::partition::{self, Stage};
use crate::run::{self, RunOptions, ShardOptions};
use crate::slurm::SlurmOptions;
use crate::{compare, plan, plot, report, store, study};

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
    /// Show what a study's model is before running it: bridge modes, vehicle suspension
    /// modes, axle loads, the crossing, resonance speeds, the internal step.
    Model {
        /// Study files (YAML).
        #[arg(required = true)]
        studies: Vec<PathBuf>,
        /// The case shown (a case id; repeat for more) [default: the first case].
        #[arg(long, value_name = "ID")]
        case: Vec<String>,
        /// Every case of each study.
        #[arg(long, conflicts_with = "case")]
        all: bool,
        /// Accept sweeps of more than 10 000 cases.
        #[arg(long)]
        yes: bool,
    },
    /// Show what an output folder holds and whether its files are intact.
    Status {
        /// The output folder of earlier runs.
        #[arg(default_value = "outputs")]
        dir: PathBuf,
    },
    /// Remove the job records (in `DIR/.vbi/jobs`) that no study's manifest in DIR uses.
    Clean {
        /// The output folder of earlier runs.
        #[arg(default_value = "outputs")]
        dir: PathBuf,
        /// Only say what would be removed.
        #[arg(long)]
        dry_run: bool,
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
        format: Vec<Format>,
        /// Times of the EPSD slices, s, comma-separated [default: 4 evenly spaced].
        #[arg(long, value_delimiter = ',', value_name = "T")]
        times: Vec<f64>,
        /// Only these studies (folder names under DIR), comma-separated [default: all].
        #[arg(long, value_delimiter = ',', value_name = "NAME")]
        study: Vec<String>,
        /// Only this case (a case id, e.g. `speed=60`; repeat for more) [default: all];
        /// sweep figures then span the chosen cases.
        #[arg(long, value_name = "ID")]
        case: Vec<String>,
    },
    /// Write a self-contained HTML summary per study: `DIR/<study>/report.html`.
    Report {
        /// The output folder of earlier runs.
        #[arg(default_value = "outputs")]
        dir: PathBuf,
        /// Only these studies (folder names under DIR), comma-separated [default: all].
        #[arg(long, value_delimiter = ',', value_name = "NAME")]
        study: Vec<String>,
    },
    /// Per study, case and output: the peak of |μ| + κσ and when, the peak σ, the peak |μ|
    /// (deterministic cases: the peak |x|); writes `DIR/<study>/summary.parquet` and prints them.
    Summary {
        /// The output folder of earlier runs.
        #[arg(default_value = "outputs")]
        dir: PathBuf,
        /// How to print: an aligned table or Markdown (display units: mm, kN), or CSV (SI).
        #[arg(long, value_enum, default_value = "table")]
        format: crate::summary::Style,
        /// Only these studies (folder names under DIR), comma-separated [default: all].
        #[arg(long, value_delimiter = ',', value_name = "NAME")]
        study: Vec<String>,
        /// Only this case (a case id; repeat for more) [default: all].
        #[arg(long, value_name = "ID")]
        case: Vec<String>,
    },
    /// Print the JSON Schema of study files (for editors: see the first line of the shipped studies).
    Schema,
    /// Print a shell completion script: `vbi-study completions bash > ~/.local/share/bash-completion/completions/vbi-study`.
    Completions {
        /// The shell.
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
    /// Print the manual page (roff): `vbi-study man > vbi-study.1; man ./vbi-study.1`.
    Man,
    /// List the vehicle library: preset names for `train: [{preset: …}]`, what they are,
    /// their main parameters and where the numbers come from.
    Vehicles,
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
        Command::Model {
            studies,
            case,
            all,
            yes,
        } => cmd_model(&studies, &case, all, yes),
        Command::Status { dir } => store::status::show(&dir),
        Command::Clean { dir, dry_run } => {
            let c = store::clean::clean(&dir, dry_run)?;
            println!(
                "{} {} job record(s) that no study in {} uses ({}); kept {} in use{}",
                if dry_run { "would remove" } else { "removed" },
                c.removed,
                dir.display(),
                store::clean::size_text(c.bytes),
                c.referenced,
                if c.newer > 0 {
                    format!(
                        " and {} newer than the last results (a run in progress or a sharded run not merged yet)",
                        c.newer
                    )
                } else {
                    String::new()
                }
            );
            Ok(())
        }
        Command::Compare { dir, times } => compare::compare_dir(&dir, times),
        Command::Plot {
            dir,
            format,
            times,
            study,
            case,
        } => cmd_plot(
            &dir,
            format,
            times,
            plot::Filter {
                studies: study,
                cases: case,
            },
        ),
        Command::Report { dir, study } => {
            let filter = plot::Filter {
                studies: study,
                cases: Vec::new(),
            };
            for p in report::report_dir(&dir, &filter)? {
                println!("{}", p.display());
            }
            Ok(())
        }
        Command::Summary {
            dir,
            format,
            study,
            case,
        } => {
            let filter = plot::Filter {
                studies: study,
                cases: case,
            };
            let (text, files) = crate::summary::summary_dir(&dir, &filter, format)?;
            print!("{text}");
            for f in &files {
                eprintln!("wrote {}", f.display());
            }
            Ok(())
        }
        Command::Completions { shell } => {
            use clap::CommandFactory;
            let mut cmd = Cli::command();
            clap_complete::generate(shell, &mut cmd, "vbi-study", &mut std::io::stdout());
            Ok(())
        }
        Command::Man => {
            use clap::CommandFactory;
            let mut out = Vec::new();
            clap_mangen::Man::new(Cli::command())
                .render(&mut out)
                .map_err(|e| Error::io("writing the manual page".to_string(), e))?;
            use std::io::Write as _;
            std::io::stdout()
                .write_all(&out)
                .map_err(|e| Error::io("writing the manual page".to_string(), e))
        }
        Command::Schema => {
            println!("{}", study::schema_json());
            Ok(())
        }
        Command::Vehicles => {
            print!("{}", crate::model::library::listing());
            Ok(())
        }
    }
}

/// The most worker threads `--jobs` may ask for.
pub const MAX_JOBS: usize = 1024;

/// `--jobs N`, else the default thread count.
fn threads(jobs: Option<usize>) -> Result<usize> {
    match jobs {
        Some(0) => Err(Error::Usage("--jobs must be at least 1".into())),
        Some(n) if n > MAX_JOBS => Err(Error::Usage(format!(
            "--jobs {n}: at most {MAX_JOBS} worker threads (this machine has {} cores)",
            run::default_threads()
        ))),
        Some(n) => Ok(n),
        None => Ok(run::default_threads()),
    }
}

fn cmd_run(a: RunArgs) -> Result<()> {
    let threads = threads(a.jobs)?;
    run::interrupt::install();
    if let Some(spec) = &a.shard {
        return cmd_run_shard(&a, spec, threads);
    }
    let opts = RunOptions {
        out: a.common.out,
        threads,
        force: a.force,
        quiet: a.quiet,
        yes: a.common.yes,
        merge: false,
    };
    let s = run::run(&a.common.studies, &opts)?;
    if !a.quiet {
        eprint!("{}", s.run_text(threads));
        for c in &s.checks {
            print!("{c}");
        }
    }
    Ok(())
}

fn cmd_run_shard(a: &RunArgs, spec: &str, threads: usize) -> Result<()> {
    let opts = ShardOptions {
        out: a.common.out.clone(),
        threads,
        force: a.force,
        quiet: a.quiet,
        yes: a.common.yes,
        shard: partition::parse(spec, |k| std::env::var(k).ok())?,
        stage: a.stage,
    };
    let s = run::run_shard(&a.common.studies, &opts)?;
    if !a.quiet {
        eprint!(
            "{}",
            s.text(
                opts.shard,
                opts.stage,
                threads,
                &a.common.studies,
                &opts.out
            )
        );
    }
    Ok(())
}

fn cmd_merge(a: MergeArgs) -> Result<()> {
    let opts = RunOptions {
        out: a.common.out,
        threads: threads(a.jobs)?,
        force: false,
        quiet: true,
        yes: a.common.yes,
        merge: true,
    };
    let s = run::run(&a.common.studies, &opts)?;
    if !a.quiet {
        eprint!("{}", s.merge_text());
    }
    Ok(())
}

fn cmd_slurm(a: SlurmArgs) -> Result<()> {
    let o = SlurmOptions {
        studies: a.common.studies,
        out: a.common.out,
        shards: a.shards,
        cpus_per_task: a.cpus_per_task,
        partition: a.partition,
        time: a.time,
        max_running: a.max_running,
        setup: a.setup,
        yes: a.common.yes,
    };
    crate::slurm::prepare(&o, a.submit)
}

fn cmd_validate(a: StudyArgs) -> Result<()> {
    for v in run::validate(&a.studies, a.yes)? {
        for w in &v.warnings {
            eprintln!("warning: {w}");
        }
        println!("{v}");
    }
    Ok(())
}

fn cmd_plan(a: StudyArgs) -> Result<()> {
    let plan = plan::build(run::load_all(&a.studies, a.yes)?);
    print!("{}", plan::describe(&plan, &a.out));
    Ok(())
}

fn cmd_model(studies: &[PathBuf], cases: &[String], all: bool, yes: bool) -> Result<()> {
    let plan = plan::build(run::load_all(studies, yes)?);
    for c in cases {
        if !plan
            .studies
            .iter()
            .any(|s| s.cases.iter().any(|k| &k.case.id == c))
        {
            let ids: Vec<&str> = plan
                .studies
                .iter()
                .flat_map(|s| s.cases.iter().map(|k| k.case.id.as_str()))
                .take(12)
                .collect();
            return Err(Error::Usage(format!(
                "--case {c}: no such case; the cases include {}",
                ids.join(", ")
            )));
        }
    }
    for sp in &plan.studies {
        let n = sp.cases.len();
        for (i, cp) in sp.cases.iter().enumerate() {
            let chosen = all || cases.contains(&cp.case.id) || (cases.is_empty() && i == 0);
            if !chosen {
                continue;
            }
            let more = if n > 1 && !all && cases.is_empty() {
                "; --case ID or --all for the others"
            } else {
                ""
            };
            println!(
                "study {}, case {} ({} of {n}{more})",
                sp.study.doc.name,
                cp.case.id,
                i + 1
            );
            print!(
                "{}",
                crate::overview::overview(&cp.model, cp.case.doc.time.end).text()
            );
            println!();
        }
    }
    Ok(())
}

fn cmd_plot(dir: &Path, formats: Vec<Format>, times: Vec<f64>, filter: plot::Filter) -> Result<()> {
    if let Some(t) = times.iter().find(|t| !t.is_finite() || **t < 0.0) {
        return Err(Error::Usage(format!(
            "--times must be times ≥ 0 s within the window, got {t}"
        )));
    }
    let files = plot::plot_dir(
        dir,
        &plot::Options {
            formats,
            times,
            filter,
        },
    )?;
    for f in &files {
        println!("{}", f.display());
    }
    eprintln!("{} figure file(s) written", files.len());
    Ok(())
}

//! `vbi-study slurm`: sbatch scripts for a sharded run — a job array per
//! stage (`spectral`, then `mc` when a study has Monte Carlo batches) and a
//! merge job, chained with `--dependency=afterok` — and their submission.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::error::{Error, Result};
use crate::plan;
use crate::run::load::load_all;
use crate::run::partition::{MAX_SHARDS, Stage, in_stage};
use crate::store::{Staging, layout};

/// What the scripts do and ask Slurm for.
#[derive(Debug, Clone)]
pub struct SlurmOptions {
    pub studies: Vec<PathBuf>,
    pub out: PathBuf,
    pub shards: usize,
    pub cpus_per_task: usize,
    pub partition: Option<String>,
    pub time: Option<String>,
    /// At most this many tasks of an array at once (`--array=0-N%K`).
    pub max_running: Option<usize>,
    /// Shell lines run before the program (`module load …`).
    pub setup: Vec<String>,
    pub yes: bool,
}

/// One script: its file name (in `DIR/slurm/`) and text.
#[derive(Debug, Clone, PartialEq)]
pub struct Script {
    pub name: &'static str,
    pub text: String,
}

/// `s` as one word for a POSIX shell.
pub fn shell_quote(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c));
    if plain {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

/// `STUDY… --out DIR` for a command line, each word quoted for the shell.
pub fn study_args(studies: &[PathBuf], out: &Path) -> String {
    let mut args: Vec<String> = studies
        .iter()
        .map(|p| shell_quote(&p.display().to_string()))
        .collect();
    args.push("--out".into());
    args.push(shell_quote(&out.display().to_string()));
    args.join(" ")
}

/// Checks the options (exit code 2 with what is valid).
pub fn check(o: &SlurmOptions) -> Result<()> {
    if o.shards == 0 || o.shards > MAX_SHARDS {
        return Err(Error::Usage(format!(
            "--shards {}: must be 1…{MAX_SHARDS} (Slurm's default MaxArraySize is 1001; \
             a sweep with more jobs runs several jobs per shard)",
            o.shards
        )));
    }
    if o.cpus_per_task == 0 {
        return Err(Error::Usage("--cpus-per-task must be at least 1".into()));
    }
    if o.max_running == Some(0) {
        return Err(Error::Usage("--max-running must be at least 1".into()));
    }
    Ok(())
}

/// `vbi-study slurm`: checks the options and the studies, writes the
/// scripts into `DIR/slurm/` and, with `and_submit`, submits them.
pub fn prepare(o: &SlurmOptions, and_submit: bool) -> Result<()> {
    check(o)?;
    // Bad studies fail here, not in a thousand array tasks.
    let plan = plan::build(load_all(&o.studies, o.yes)?);
    let spectral = plan
        .jobs
        .iter()
        .filter(|j| in_stage(&j.kind, Stage::Spectral))
        .count();
    let mc = plan.jobs.len() - spectral;
    if o.shards > spectral {
        eprintln!(
            "warning: {} shards for {spectral} spectral jobs: some tasks will have nothing to do",
            o.shards
        );
    }
    let program =
        std::env::current_exe().map_err(|e| Error::io("finding the path of this program", e))?;
    let cwd = std::env::current_dir().map_err(|e| Error::io("reading the current folder", e))?;
    let scripts = scripts(o, &program, &cwd, mc > 0);
    let dir = o.out.join("slurm");
    std::fs::create_dir_all(dir.join("logs"))
        .map_err(|e| Error::io(format!("creating {}", dir.display()), e))?;
    let staging = Staging::new(layout::vbi(&o.out).join("slurm-staging"))?;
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
        o.shards,
        o.cpus_per_task,
        if o.cpus_per_task == 1 { "" } else { "s" }
    );
    if and_submit {
        let ids = submit(&dir, &scripts)?;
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

/// The scripts, for the program at `program` run from folder `cwd` (the
/// jobs `cd` there, so the study paths and `--out` mean what they mean
/// here, and the manifest records the same study path as a local run).
pub fn scripts(o: &SlurmOptions, program: &Path, cwd: &Path, has_mc: bool) -> Vec<Script> {
    let q = |p: &Path| shell_quote(&p.display().to_string());
    let logs = cwd.join(&o.out).join("slurm").join("logs");
    let mut args = study_args(&o.studies, &o.out);
    if o.yes {
        args.push_str(" --yes");
    }
    let header = |name: &str, array: bool| {
        let mut h = vec![
            "#!/bin/bash".to_string(),
            format!(
                "# Written by vbi-study {} (`vbi-study slurm`); submit with submit.sh next to it.",
                env!("CARGO_PKG_VERSION")
            ),
            format!("#SBATCH --job-name=vbi-{name}"),
        ];
        if array {
            let throttle = o.max_running.map(|k| format!("%{k}")).unwrap_or_default();
            h.push(format!("#SBATCH --array=0-{}{throttle}", o.shards - 1));
        }
        h.push(format!("#SBATCH --cpus-per-task={}", o.cpus_per_task));
        h.push("#SBATCH --ntasks=1".into());
        if let Some(p) = &o.partition {
            h.push(format!("#SBATCH --partition={p}"));
        }
        if let Some(t) = &o.time {
            h.push(format!("#SBATCH --time={t}"));
        }
        h.push(format!("#SBATCH --chdir={}", cwd.display()));
        let log = if array { "%x-%A_%a.out" } else { "%x-%j.out" };
        h.push(format!("#SBATCH --output={}", logs.join(log).display()));
        // A requeued task reruns its shard; finished jobs are skipped.
        h.push("#SBATCH --requeue".into());
        h.push("set -eo pipefail".into());
        h.extend(o.setup.iter().cloned());
        h
    };
    let body = |name: &'static str, array: bool, command: String| {
        let mut lines = header(name, array);
        lines.push(format!("exec {} {command}", q(program)));
        Script {
            name: match name {
                "spectral" => "spectral.sbatch",
                "mc" => "mc.sbatch",
                _ => "merge.sbatch",
            },
            text: lines.join("\n") + "\n",
        }
    };
    let mut out = vec![body(
        "spectral",
        true,
        format!("run --shard slurm --stage spectral {args}"),
    )];
    if has_mc {
        out.push(body(
            "mc",
            true,
            format!("run --shard slurm --stage mc {args}"),
        ));
    }
    out.push(body("merge", false, format!("merge {args}")));
    let dir = o.out.join("slurm");
    let mut submit = vec![
        "#!/bin/bash".to_string(),
        "# Submits the arrays and the merge, each after the previous one succeeded.".into(),
        "set -euo pipefail".into(),
        format!("cd {}", q(cwd)),
        "after=".into(),
    ];
    for s in &out {
        let var = s.name.trim_end_matches(".sbatch");
        submit.push(format!(
            "{var}=$(sbatch --parsable --kill-on-invalid-dep=yes ${{after:+--dependency=afterok:$after}} {})",
            q(&dir.join(s.name))
        ));
        submit.push(format!("{var}=${{{var}%%;*}}; after=${var}"));
    }
    let ids: Vec<String> = out
        .iter()
        .map(|s| {
            let v = s.name.trim_end_matches(".sbatch");
            format!("{v}=${v}")
        })
        .collect();
    submit.push(format!("echo \"submitted: {}\"", ids.join(" ")));
    out.push(Script {
        name: "submit.sh",
        text: submit.join("\n") + "\n",
    });
    out
}

/// Submits the scripts in `dir` in order, each after the previous one
/// succeeded; returns `(stage, job id)`.
pub fn submit(dir: &Path, scripts: &[Script]) -> Result<Vec<(String, String)>> {
    let mut ids: Vec<(String, String)> = Vec::new();
    for s in scripts.iter().filter(|s| s.name.ends_with(".sbatch")) {
        let mut cmd = Command::new("sbatch");
        cmd.args(["--parsable", "--kill-on-invalid-dep=yes"]);
        if let Some((_, id)) = ids.last() {
            cmd.arg(format!("--dependency=afterok:{id}"));
        }
        cmd.arg(dir.join(s.name));
        let out = run_with_timeout(cmd, Duration::from_secs(120))?;
        let id = out.trim().split(';').next().unwrap_or_default().to_string();
        if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
            return Err(Error::Usage(format!(
                "sbatch {}: expected a job id, got {out:?}",
                s.name
            )));
        }
        ids.push((s.name.trim_end_matches(".sbatch").to_string(), id));
    }
    Ok(ids)
}

/// Runs a command, failing if it exits non-zero or runs longer than
/// `limit` (a controller that does not answer must not hang `--submit`).
fn run_with_timeout(mut cmd: Command, limit: Duration) -> Result<String> {
    let what = format!("{cmd:?}");
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| {
            if e.kind() == std::io::ErrorKind::NotFound {
                Error::Usage(
                    "sbatch is not on PATH: --submit needs a Slurm login node (or submit the scripts with submit.sh there)"
                        .into(),
                )
            } else {
                Error::io(format!("starting {what}"), e)
            }
        })?;
    let t0 = Instant::now();
    loop {
        match child.try_wait() {
            Ok(Some(_)) => break,
            Ok(None) if t0.elapsed() > limit => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(Error::io(
                    what.clone(),
                    std::io::Error::other(format!("no answer in {} s", limit.as_secs())),
                ));
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(50)),
            Err(e) => return Err(Error::io(format!("waiting for {what}"), e)),
        }
    }
    let o = child
        .wait_with_output()
        .map_err(|e| Error::io(format!("reading {what}"), e))?;
    if !o.status.success() {
        return Err(Error::Usage(format!(
            "{what} failed ({}): {}",
            o.status,
            String::from_utf8_lossy(&o.stderr).trim()
        )));
    }
    Ok(String::from_utf8_lossy(&o.stdout).into_owned())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts() -> SlurmOptions {
        SlurmOptions {
            studies: vec!["studies/a b.yaml".into(), "s/c.yaml".into()],
            out: "res".into(),
            shards: 4,
            cpus_per_task: 2,
            partition: Some("short".into()),
            time: Some("01:00:00".into()),
            max_running: Some(3),
            setup: vec!["module load gcc".into()],
            yes: false,
        }
    }

    #[test]
    fn quoting_survives_the_shell() {
        for s in ["plain/path.yaml", "a b", "it's", "", "$HOME", "x;rm -rf /"] {
            let out = Command::new("sh")
                .args(["-c", &format!("printf %s {}", shell_quote(s))])
                .output()
                .unwrap();
            assert_eq!(String::from_utf8_lossy(&out.stdout), s);
        }
    }

    #[test]
    fn scripts_chain_two_arrays_and_the_merge() {
        let s = scripts(
            &opts(),
            Path::new("/opt/vbi study"),
            Path::new("/home/u/p"),
            true,
        );
        let names: Vec<&str> = s.iter().map(|s| s.name).collect();
        assert_eq!(
            names,
            ["spectral.sbatch", "mc.sbatch", "merge.sbatch", "submit.sh"]
        );
        let spectral = &s[0].text;
        for line in [
            "#SBATCH --array=0-3%3",
            "#SBATCH --cpus-per-task=2",
            "#SBATCH --partition=short",
            "#SBATCH --time=01:00:00",
            "#SBATCH --chdir=/home/u/p",
            "#SBATCH --output=/home/u/p/res/slurm/logs/%x-%A_%a.out",
            "module load gcc",
            "exec '/opt/vbi study' run --shard slurm --stage spectral 'studies/a b.yaml' s/c.yaml --out res",
        ] {
            assert!(
                spectral.lines().any(|l| l == line),
                "{line} in:\n{spectral}"
            );
        }
        assert!(s[1].text.contains("run --shard slurm --stage mc"));
        assert!(!s[2].text.contains("--array"));
        assert!(
            s[2].text
                .contains("exec '/opt/vbi study' merge 'studies/a b.yaml' s/c.yaml --out res")
        );
        let submit = &s[3].text;
        let mc = submit
            .lines()
            .position(|l| l.contains("res/slurm/mc.sbatch"))
            .unwrap();
        let merge = submit
            .lines()
            .position(|l| l.contains("res/slurm/merge.sbatch"))
            .unwrap();
        assert!(mc < merge && submit.contains("--dependency=afterok:$after"));
        // Without Monte Carlo: one array, then the merge.
        let s = scripts(&opts(), Path::new("/b"), Path::new("/c"), false);
        assert_eq!(s.len(), 3);
        // The submit script is valid shell.
        let st = Command::new("bash")
            .args(["-n", "-c", &s[2].text])
            .status()
            .unwrap();
        assert!(st.success());
    }

    #[test]
    fn bad_options_say_what_is_valid() {
        for (o, frag) in [
            (
                SlurmOptions {
                    shards: 0,
                    ..opts()
                },
                "1…1000",
            ),
            (
                SlurmOptions {
                    shards: 1001,
                    ..opts()
                },
                "MaxArraySize",
            ),
            (
                SlurmOptions {
                    cpus_per_task: 0,
                    ..opts()
                },
                "--cpus-per-task",
            ),
            (
                SlurmOptions {
                    max_running: Some(0),
                    ..opts()
                },
                "--max-running",
            ),
        ] {
            let e = check(&o).unwrap_err();
            assert!(e.to_string().contains(frag), "{e}");
            assert_eq!(e.exit_code(), crate::error::ExitCode::BadInput);
        }
        assert!(check(&opts()).is_ok());
    }
}

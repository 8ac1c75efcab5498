//! `cargo xtask`'s launcher: builds the `xtask` CLI in release, shows cargo's output only when there is
//! something to build (a first run compiles the whole workspace for minutes, which must not look like a
//! hang), then runs the CLI with the same arguments. Later runs print nothing of their own.
//!
//! It has no dependencies, so cargo builds it in about a second before anything else.

use std::io::{BufRead, BufReader, IsTerminal, Write};
use std::process::{Command, ExitCode, Stdio};

/// Printed once, before cargo's own lines, when the build has work to do.
const BANNER: &str = "cargo xtask: building the workspace in release (a first build takes about 6 min on 2 cores; later runs start at once)…";

fn main() -> ExitCode {
    match run() {
        Ok(code) => code,
        Err(msg) => {
            eprintln!("cargo xtask: {msg}");
            ExitCode::from(2)
        }
    }
}

fn run() -> Result<ExitCode, String> {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
    let color = if std::io::stderr().is_terminal() {
        "always"
    } else {
        "never"
    };
    let mut child = Command::new(&cargo)
        .args(["build", "--release", "--package", "xtask", "--color", color])
        .stdin(Stdio::null())
        .stdout(Stdio::inherit())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start {}: {e}", cargo.to_string_lossy()))?;
    let stderr = child.stderr.take().expect("stderr is piped");
    let mut err = std::io::stderr();
    // Cargo says only "Finished …" when nothing needs building; anything else (Downloading, Compiling,
    // Blocking, a warning, an error) switches to forwarding every line as it comes.
    let mut loud = false;
    for line in BufReader::new(stderr).lines() {
        let line = line.map_err(|e| format!("reading cargo's output: {e}"))?;
        if !loud && !line.contains("Finished") && !line.trim().is_empty() {
            loud = true;
            let _ = writeln!(err, "{BANNER}");
        }
        if loud {
            let _ = writeln!(err, "{line}");
        }
    }
    let status = child
        .wait()
        .map_err(|e| format!("waiting for cargo: {e}"))?;
    if !status.success() {
        return Ok(ExitCode::from(
            status.code().unwrap_or(1).clamp(1, 255) as u8
        ));
    }
    let me = std::env::current_exe().map_err(|e| format!("locating the launcher: {e}"))?;
    let cli = me.with_file_name(format!("xtask{}", std::env::consts::EXE_SUFFIX));
    let mut cmd = Command::new(&cli);
    cmd.args(std::env::args_os().skip(1));
    exec(cmd, &cli)
}

/// Replaces this process with the CLI, so its exit code and signals (Ctrl-C) are the CLI's own.
#[cfg(unix)]
fn exec(mut cmd: Command, cli: &std::path::Path) -> Result<ExitCode, String> {
    use std::os::unix::process::CommandExt;
    let e = cmd.exec();
    Err(format!("cannot run {}: {e}", cli.display()))
}

/// Runs the CLI and passes its exit code on.
#[cfg(not(unix))]
fn exec(mut cmd: Command, cli: &std::path::Path) -> Result<ExitCode, String> {
    let status = cmd
        .status()
        .map_err(|e| format!("cannot run {}: {e}", cli.display()))?;
    Ok(ExitCode::from(
        status.code().unwrap_or(1).clamp(0, 255) as u8
    ))
}

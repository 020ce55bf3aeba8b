//! What the CLI shows while it works and how it reports: verbosity, progress spinners, JSON.
//!
//! The verbosity is set once from the global `-v` / `-q` flags before any subcommand runs
//! ([`set_verbosity`]) and read by every subcommand, so their signatures stay free of it.
//! Progress goes to stderr and only when stderr is a terminal and output is not quiet: piped
//! and CI runs see none of it. Results go to stdout: human lines ([`say`], [`detail`]) or,
//! with `--json`, exactly one JSON object ([`print_json`]).

use std::io::IsTerminal;
use std::sync::atomic::{AtomicU8, Ordering};
use std::time::Duration;

use indicatif::{ProgressBar, ProgressStyle};

/// How much the CLI prints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Verbosity {
    /// `-q`: errors only (and the JSON object when asked for).
    Quiet,
    /// The default: a short summary of what was done and written.
    Normal,
    /// `-v`: also search statistics, every warning and each stage's time.
    Verbose,
}

/// The spinner line: a turning bar, the stage's name and its elapsed time.
const SPINNER: &str = "{spinner} {msg} {elapsed}";

static VERBOSITY: AtomicU8 = AtomicU8::new(1);

/// Sets the verbosity from the count of `-v` and `-q` flags (`-q` wins).
pub fn set_verbosity(verbose: u8, quiet: bool) {
    let level = match (quiet, verbose) {
        (true, _) => Verbosity::Quiet,
        (false, 0) => Verbosity::Normal,
        (false, _) => Verbosity::Verbose,
    };
    VERBOSITY.store(level as u8, Ordering::Relaxed);
}

/// The verbosity set by [`set_verbosity`] (normal when never set).
pub fn verbosity() -> Verbosity {
    match VERBOSITY.load(Ordering::Relaxed) {
        0 => Verbosity::Quiet,
        1 => Verbosity::Normal,
        _ => Verbosity::Verbose,
    }
}

/// Prints a result line on stdout unless quiet or `json` (the JSON object replaces it).
pub fn say(json: bool, line: impl std::fmt::Display) {
    if !json && verbosity() >= Verbosity::Normal {
        println!("{line}");
    }
}

/// `println!` unless quiet: a subcommand's human result lines. JSON objects use `println!` (or
/// [`print_json`]), so `-q --json` still prints them.
macro_rules! sayln {
    ($($arg:tt)*) => {
        if $crate::cli::progress::verbosity() >= $crate::cli::progress::Verbosity::Normal {
            println!($($arg)*);
        }
    };
}
pub(crate) use sayln;

/// Prints a detail line on stderr with `-v` only (stderr, so `--json` output stays one object).
pub fn detail(line: impl std::fmt::Display) {
    if verbosity() >= Verbosity::Verbose {
        eprintln!("{line}");
    }
}

/// Prints a warning on stderr unless quiet.
pub fn warn(line: impl std::fmt::Display) {
    if verbosity() >= Verbosity::Normal {
        eprintln!("warning: {line}");
    }
}

/// Prints `value` as one pretty JSON object on stdout.
///
/// # Errors
/// When it cannot be serialised (an internal error: our summaries are plain data).
pub fn print_json(value: &impl serde::Serialize) -> anyhow::Result<()> {
    println!("{}", serde_json::to_string_pretty(value)?);
    Ok(())
}

/// A running stage: a spinner with the stage's name and elapsed time on a terminal, nothing
/// otherwise. With `-v` its time is printed when it ends.
pub struct Stage {
    bar: ProgressBar,
    name: &'static str,
    started: std::time::Instant,
}

/// Starts showing `name` (e.g. `planning 20 machines`) as a stage.
pub fn stage(name: &'static str) -> Stage {
    let shown = verbosity() >= Verbosity::Normal && std::io::stderr().is_terminal();
    let bar = if shown {
        let bar = ProgressBar::new_spinner();
        // SPINNER is a literal the unit test below parses, so this fallback never shows.
        let style = ProgressStyle::with_template(SPINNER)
            .unwrap_or_else(|_| ProgressStyle::default_spinner());
        bar.set_style(style);
        bar.enable_steady_tick(Duration::from_millis(120));
        bar
    } else {
        ProgressBar::hidden()
    };
    bar.set_message(name);
    Stage {
        bar,
        name,
        started: std::time::Instant::now(),
    }
}

impl Stage {
    /// Replaces the spinner's text, e.g. to say which file is being written.
    pub fn message(&self, text: impl Into<std::borrow::Cow<'static, str>>) {
        self.bar.set_message(text);
    }
}

impl Drop for Stage {
    fn drop(&mut self) {
        self.bar.finish_and_clear();
        detail(format_args!(
            "{}: {:.3} s",
            self.name,
            self.started.elapsed().as_secs_f64()
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spinner_template_parses() {
        assert!(ProgressStyle::with_template(SPINNER).is_ok());
    }

    #[test]
    fn quiet_wins_over_verbose() {
        set_verbosity(2, true);
        assert_eq!(verbosity(), Verbosity::Quiet);
        set_verbosity(1, false);
        assert_eq!(verbosity(), Verbosity::Verbose);
        set_verbosity(0, false);
        assert_eq!(verbosity(), Verbosity::Normal);
    }
}

//! Which log records reach stderr, and how they look.
//!
//! A person at a terminal running `serve` sees the lines printed for them (the
//! URL, a bar per scan, one line per scan with its changes) and warnings; `-v`
//! adds the daemon's info records, `-vv` debug. A daemon whose stderr is a log
//! (journald, a file) logs info records by default, less the per-10 % read
//! records and the schema migrations, which need `-v`. `--log-format json` is
//! for log collectors and gets every info record. `SCAN2TWIN_LOG` (an
//! `EnvFilter` directive such as `scan2twin=debug`) overrides all of this.

use std::io::IsTerminal;

use super::LogFormat;

/// Records a daemon's log leaves out unless asked for with `-v`: the read's
/// per-10 % progress (a bar shows it on a terminal; `GET /scans/{id}` has it)
/// and the schema migrations a new data folder runs once.
const CHATTY_TARGETS: [&str; 2] = [
    "scan2twin_geom::ingest::progress",
    "scan2twin_library::migrations",
];

/// What the command line asked for.
pub struct Choice {
    /// How many `-v`.
    pub verbose: u8,
    /// `-q`: errors only.
    pub quiet: bool,
    pub format: LogFormat,
    /// The command is `serve` (a daemon's log is its operators' view of it).
    pub serving: bool,
}

/// The `EnvFilter` directives for `choice`, with stderr a terminal or not.
fn directives(choice: &Choice, terminal: bool) -> String {
    let level = |verbose: u8| match verbose {
        0 => "warn",
        1 => "info",
        2 => "debug",
        _ => "trace",
    };
    if choice.quiet {
        return "error".into();
    }
    if !choice.serving {
        return level(choice.verbose).into();
    }
    match (choice.format, choice.verbose, terminal) {
        (LogFormat::Json, v, _) => level(v + 1).into(),
        (LogFormat::Text, 0, true) => "warn".into(),
        (LogFormat::Text, 0, false) => {
            let quiet: Vec<String> = CHATTY_TARGETS.iter().map(|t| format!("{t}=warn")).collect();
            format!("info,{}", quiet.join(","))
        }
        (LogFormat::Text, v, _) => level(v).into(),
    }
}

/// Installs the process's tracing subscriber (on stderr).
pub fn init(choice: &Choice) {
    let terminal = std::io::stderr().is_terminal();
    let filter = tracing_subscriber::EnvFilter::try_from_env("SCAN2TWIN_LOG")
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(directives(choice, terminal)));
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr);
    let _ = match choice.format {
        LogFormat::Json => builder.json().try_init(),
        // Colour only for a person at a terminal, never into a log file.
        LogFormat::Text => builder.with_ansi(terminal).try_init(),
    };
}

/// Whether `serve` should draw a bar per scan: text logs on a terminal, not `-q`.
pub fn bars_wanted(format: LogFormat, quiet: bool) -> bool {
    format == LogFormat::Text && !quiet && std::io::stderr().is_terminal()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn serve(format: LogFormat, verbose: u8) -> Choice {
        Choice {
            verbose,
            quiet: false,
            format,
            serving: true,
        }
    }

    #[test]
    fn a_terminal_gets_warnings_and_a_log_the_daemon_records_without_the_chatty_ones() {
        assert_eq!(directives(&serve(LogFormat::Text, 0), true), "warn");
        let log = directives(&serve(LogFormat::Text, 0), false);
        assert!(log.starts_with("info,"), "{log}");
        for target in CHATTY_TARGETS {
            assert!(log.contains(&format!("{target}=warn")), "{log}");
        }
    }

    #[test]
    fn verbose_and_json_get_every_record() {
        assert_eq!(directives(&serve(LogFormat::Text, 1), true), "info");
        assert_eq!(directives(&serve(LogFormat::Text, 1), false), "info");
        assert_eq!(directives(&serve(LogFormat::Json, 0), false), "info");
        assert_eq!(directives(&serve(LogFormat::Json, 1), true), "debug");
    }

    #[test]
    fn one_shot_commands_and_quiet_keep_their_levels() {
        let mut c = serve(LogFormat::Text, 0);
        c.serving = false;
        assert_eq!(directives(&c, true), "warn");
        c.verbose = 2;
        assert_eq!(directives(&c, false), "debug");
        c.quiet = true;
        assert_eq!(directives(&c, false), "error");
    }
}

//! `ngdctl completions SHELL` (clap_complete) and `ngdctl man` (clap_mangen): generated
//! from the same clap definitions as the parser, so they always match the options.

use super::{write_stdout, Cli};
use crate::error::{Error, Result};
use crate::export::FileSet;
use clap::{Args, CommandFactory};
use std::path::PathBuf;

#[derive(Debug, Args)]
pub struct CompletionsArgs {
    /// Shell to generate the completion script for.
    #[arg(value_enum)]
    pub shell: clap_complete::Shell,
}

#[derive(Debug, Args)]
pub struct ManArgs {
    /// Write one page per command (ngdctl.1, ngdctl-design.1, ngdctl-plant-check.1, …) into
    /// DIR instead of printing ngdctl.1 on stdout.
    #[arg(long, value_name = "DIR")]
    pub dir: Option<PathBuf>,
}

/// The completion script on stdout (rendered in memory first, so a closed pipe is not a panic).
pub fn completions(args: CompletionsArgs) -> Result<()> {
    let mut buf = Vec::new();
    clap_complete::generate(args.shell, &mut Cli::command(), "ngdctl", &mut buf);
    write_stdout(&buf)
}

/// The man pages: the page of `cmd` and, recursively, of each of its subcommands (not `help`).
fn pages(cmd: clap::Command, out: &mut Vec<(String, Vec<u8>)>) -> Result<()> {
    for sub in cmd.get_subcommands().filter(|s| !s.is_hide_set()).cloned() {
        pages(sub, out)?;
    }
    let man = clap_mangen::Man::new(cmd);
    let mut buf = Vec::new();
    man.render(&mut buf)
        .map_err(|e| render_failure(&man.get_filename(), e))?;
    out.push((man.get_filename(), buf));
    Ok(())
}

/// A man page that could not be rendered is an output failure (exit code 8), like a file
/// that could not be written: nothing numerical is involved.
fn render_failure(page: &str, problem: impl std::fmt::Display) -> Error {
    Error::output(page, format!("cannot render the man page: {problem}"))
}

/// `ngdctl man`: ngdctl.1 on stdout, or every page written atomically into `--dir`.
pub fn man(args: ManArgs) -> Result<()> {
    let mut cmd = Cli::command().disable_help_subcommand(true);
    cmd.build();
    let mut all = Vec::new();
    pages(cmd, &mut all)?;
    match args.dir {
        None => {
            // The top-level page comes last.
            let (_, top) = all
                .pop()
                .ok_or_else(|| render_failure("ngdctl.1", "no page rendered"))?;
            write_stdout(&top)
        }
        Some(dir) => {
            let mut fs = FileSet::new();
            for (name, bytes) in all {
                fs.add(name, bytes);
            }
            fs.commit(&dir).map(|_| ())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_man_page_render_failure_is_an_output_error() {
        let e = render_failure("ngdctl-design.1", "broken pipe");
        assert_eq!(e.exit_code(), 8);
        assert_eq!(
            e.to_string(),
            "ngdctl-design.1: cannot render the man page: broken pipe"
        );
    }
}

//! Progress reporting: indicatif bars in the binary, nothing at all in tests and libraries.

use indicatif::{ProgressBar, ProgressStyle};

/// Whether to draw progress bars. Library calls take one of these so the same code runs
/// silently under `cargo test` and visibly from the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Progress {
    visible: bool,
}

impl Progress {
    /// Draws nothing.
    pub fn hidden() -> Self {
        Self { visible: false }
    }

    /// Draws bars on stderr.
    pub fn visible() -> Self {
        Self { visible: true }
    }

    /// A bar of `len` units labelled `prefix`, or a hidden one.
    pub fn bar(&self, len: u64, prefix: &str) -> ProgressBar {
        if !self.visible {
            return ProgressBar::hidden();
        }
        let style = ProgressStyle::with_template(
            "{prefix:>14} [{elapsed_precise}] {bar:30} {pos}/{len} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar());
        ProgressBar::new(len)
            .with_style(style)
            .with_prefix(prefix.to_owned())
    }

    /// Prints a line above `bar`; when the bar is not drawn (stderr is not a terminal) but
    /// progress is wanted, prints it to stderr directly so logs still get the line.
    pub fn log(&self, bar: &ProgressBar, line: &str) {
        if !self.visible {
            return;
        }
        if bar.is_hidden() {
            eprintln!("{line}");
        } else {
            bar.println(line);
        }
    }
}

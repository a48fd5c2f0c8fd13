//! Progress on standard error for the long commands (hidden when stderr is not a terminal,
//! e.g. in CI): what a person watches, never part of a result.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// A spinner whose message says what is being worked on.
pub fn spinner() -> ProgressBar {
    let bar = ProgressBar::new_spinner();
    bar.set_draw_target(ProgressDrawTarget::stderr());
    bar.enable_steady_tick(std::time::Duration::from_millis(120));
    bar
}

/// A bar of `len` units drawn with the indicatif `template` (a constant of the caller).
pub fn bar(len: u64, template: &str) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template(template)
            .expect("a valid template")
            .progress_chars("=> "),
    );
    bar
}

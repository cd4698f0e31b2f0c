//! Progress display: a bar on a terminal, plain `ALF_PROGRESS NN%` lines otherwise (the form
//! render-farm managers parse).

use covray_core::render::Progress;
use std::io::{IsTerminal, Write};
use std::sync::Mutex;
use std::time::Instant;

/// Prints progress to stderr.
pub struct Bar {
    quiet: bool,
    tty: bool,
    start: Instant,
    last: Mutex<i64>,
}

impl Bar {
    /// A bar, silent when `quiet`.
    pub fn new(quiet: bool) -> Bar {
        Bar { quiet, tty: std::io::stderr().is_terminal(), start: Instant::now(), last: Mutex::new(-1) }
    }

    /// Ends the bar's line.
    pub fn finish(&self) {
        if !self.quiet && self.tty {
            eprintln!();
        }
    }
}

impl Progress for Bar {
    fn update(&self, f: f64) {
        if self.quiet {
            return;
        }
        let pct = (f * 100.0).floor() as i64;
        let mut last = self.last.lock().unwrap_or_else(|e| e.into_inner());
        let step = if self.tty { 1 } else { 10 };
        if pct < *last + step && pct != 100 || pct == *last {
            return;
        }
        *last = pct;
        let t = self.start.elapsed().as_secs_f64();
        let eta = if f > 0.0 { t * (1.0 - f) / f } else { 0.0 };
        let mut err = std::io::stderr().lock();
        if self.tty {
            let n = (f * 40.0) as usize;
            let _ = write!(
                err,
                "\r[{}{}] {pct:3}%  {t:.1}s elapsed, {eta:.1}s left ",
                "#".repeat(n),
                " ".repeat(40 - n)
            );
        } else {
            let _ = writeln!(err, "ALF_PROGRESS {pct}%");
        }
        let _ = err.flush();
    }
}

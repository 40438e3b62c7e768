//! MuJoCo's warnings and errors, through a handler of ours instead of MuJoCo's default one
//! (which writes `MUJOCO_LOG.TXT` into the working directory): each message goes to stderr and
//! is kept for the thread that raised it — the one stepping the simulation — so that the run
//! can put it into its log (`/events`) with [`take_warnings`].
use mujoco_rs::prelude::*;
use std::cell::RefCell;
use std::io::Write as _;
use std::sync::Once;

/// Messages kept per thread between two [`take_warnings`]; more are counted on stderr only.
const KEEP: usize = 64;

thread_local! {
    static PENDING: RefCell<Vec<String>> = const { RefCell::new(Vec::new()) };
}

static INSTALL: Once = Once::new();

/// Installs the handler (once per process; every scene build calls it before MuJoCo runs).
pub fn install_handler() {
    INSTALL.call_once(|| {
        // SAFETY: inside `call_once`, before this process composes or steps any scene (every
        // build calls this first), so no other thread uses MuJoCo. `on_message` is thread-safe
        // (thread-local state only) and never calls `mju_error`.
        unsafe {
            mujoco_rs::logging::set_log_handler(on_message);
            // The hook enables every info topic (per-step timing among them): keep them off.
            set_log_config(log_config().with_topics(0));
        }
    });
}

fn on_message(message: &MjLogMessage) {
    let level = message.level();
    let kind = match level {
        MjtLogLevel::mjLOG_WARNING => "warning",
        MjtLogLevel::mjLOG_ERROR => "error",
        MjtLogLevel::mjLOG_DEBUG | MjtLogLevel::mjLOG_INFO => return,
    };
    let mut text = message.subject().trim().to_string();
    if let Some(body) = message.body().map(str::trim).filter(|b| !b.is_empty()) {
        text.push_str(": ");
        text.push_str(&body.replace('\n', " "));
    }
    // A panic here would abort (FFI boundary): ignore a closed stderr.
    let _ = writeln!(std::io::stderr(), "MuJoCo {kind}: {text}");
    let _ = PENDING.try_with(|p| {
        if let Ok(mut p) = p.try_borrow_mut()
            && p.len() < KEEP
        {
            p.push(text);
        }
    });
}

/// The MuJoCo warnings raised on this thread since the last call (empty, without allocating,
/// when there were none).
pub fn take_warnings() -> Vec<String> {
    PENDING
        .try_with(|p| {
            p.try_borrow_mut()
                .map(|mut p| std::mem::take(&mut *p))
                .unwrap_or_default()
        })
        .unwrap_or_default()
}

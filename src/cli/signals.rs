//! The process's environment: SIGINT and SIGTERM as a cancel flag, and a private runtime folder
//! for Mesa's lavapipe when none is set.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Mesa's lavapipe warns on every start when XDG_RUNTIME_DIR is unset; point it at a private
/// folder of our own then.
pub fn ensure_runtime_dir() {
    if std::env::var_os("XDG_RUNTIME_DIR").is_some() {
        return;
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::DirBuilderExt;
        let dir = std::env::temp_dir().join("skytrack-runtime");
        let made = std::fs::DirBuilder::new().mode(0o700).create(&dir);
        if made.is_ok() || dir.is_dir() {
            // SAFETY: called first thing in main, before any other thread exists.
            unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
        }
    }
}

/// SIGINT and SIGTERM raise `cancel` (a run stops before its next step) and record which
/// arrived; a second signal while `cancel` is raised ends the process at once.
pub struct Signals {
    /// Raised by the first signal.
    pub cancel: Arc<AtomicBool>,
    term: Arc<AtomicBool>,
}

impl Signals {
    /// Installs the handlers.
    pub fn install() -> Self {
        use signal_hook::consts::{SIGINT, SIGTERM};
        use signal_hook::flag;
        let cancel = Arc::new(AtomicBool::new(false));
        let term = Arc::new(AtomicBool::new(false));
        for (signal, code) in [(SIGINT, 130), (SIGTERM, 143)] {
            // Registration fails only for forbidden signals; these two are allowed.
            let _ = flag::register_conditional_shutdown(signal, code, Arc::clone(&cancel));
            let _ = flag::register(signal, Arc::clone(&cancel));
        }
        let _ = flag::register(SIGTERM, Arc::clone(&term));
        Self { cancel, term }
    }

    /// 143 after SIGTERM, else 130.
    pub fn exit_code(&self) -> u8 {
        if self.term.load(Ordering::Relaxed) {
            143
        } else {
            130
        }
    }
}

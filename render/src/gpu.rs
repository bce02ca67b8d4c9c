//! The graphics device: an adapter chosen once, its device and queue. Made once per thread and
//! adapter choice ([`Gpu::for_this_thread`]) and shared by every renderer that thread makes —
//! the runs a study's worker runs one after another, a vector environment's copies — so that a
//! run does not pay for a device of its own. Each renderer keeps its own buffers, targets and
//! pipelines on it; results do not depend on sharing.
//!
//! One device per *thread*, not per process: renderers on different threads that share a device
//! share its one queue, and on a CPU driver (lavapipe) their frames then run one after another —
//! a 2-thread rendered study took 1.5× as long on one shared device as on one device per thread.
//! A [`Gpu`] may still be shared across threads on purpose ([`Renderer::on`](crate::Renderer::on)
//! takes an `Arc<Gpu>`); frames stay correct.

use std::cell::RefCell;
use std::sync::Arc;

use crate::adapter::{AdapterChoice, AdapterReport, select, with_instance};
use crate::error::RenderError;

/// An adapter, its device and its queue.
pub struct Gpu {
    pub(crate) adapter: wgpu::Adapter,
    pub(crate) device: wgpu::Device,
    pub(crate) queue: wgpu::Queue,
    report: AdapterReport,
}

thread_local! {
    /// The devices this thread made so far, by the choice that made them.
    static MADE: RefCell<Vec<(AdapterChoice, Arc<Gpu>)>> = const { RefCell::new(Vec::new()) };
}

impl Gpu {
    /// Chooses an adapter and creates a device of its own on it, one thread at a time, on the
    /// process's one instance for the choice's backends.
    pub fn new(choice: &AdapterChoice) -> Result<Self, RenderError> {
        with_instance(choice, |instance| Self::on(instance, choice))?
    }

    fn on(instance: &wgpu::Instance, choice: &AdapterChoice) -> Result<Self, RenderError> {
        let adapter = select(instance, choice)?;
        let report = AdapterReport::of(&adapter.get_info());
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("skytrack"),
            required_features: wgpu::Features::empty(),
            required_limits: wgpu::Limits::downlevel_defaults().using_resolution(limits),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|source| RenderError::Device {
            adapter: report.name.clone(),
            source,
        })?;
        Ok(Self {
            adapter,
            device,
            queue,
            report,
        })
    }

    /// This thread's device for `choice`: made on first use, the same one afterwards. A choice
    /// that fails is tried again on the next call (nothing is kept of a failure).
    pub fn for_this_thread(choice: &AdapterChoice) -> Result<Arc<Self>, RenderError> {
        let made = MADE.with_borrow(|made| {
            made.iter()
                .find(|(c, _)| c == choice)
                .map(|(_, gpu)| Arc::clone(gpu))
        });
        if let Some(gpu) = made {
            return Ok(gpu);
        }
        let gpu = Arc::new(Self::new(choice)?);
        MADE.with_borrow_mut(|made| made.push((choice.clone(), Arc::clone(&gpu))));
        Ok(gpu)
    }

    /// Lets go of this thread's devices: each is destroyed once the renderers using it are
    /// gone. A worker thread calls this before it ends: a thread's own destructors may still be
    /// running when a scoped pool's join returns, and a device destroyed while the process
    /// exits races the drivers' exit handlers (a corrupted heap, about one 2-thread rendered
    /// study in 30).
    pub fn release_this_thread() {
        let made = MADE.with_borrow_mut(std::mem::take);
        drop(made);
    }

    /// The adapter, as reported.
    pub fn adapter(&self) -> &AdapterReport {
        &self.report
    }

    /// The largest side of a 2D texture on this device (px).
    pub fn max_texture_side(&self) -> u32 {
        self.device.limits().max_texture_dimension_2d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_choice_gives_one_device_per_thread_and_a_failed_choice_keeps_nothing() {
        let (Ok(a), Ok(b)) = (
            Gpu::for_this_thread(&AdapterChoice::Auto),
            Gpu::for_this_thread(&AdapterChoice::Auto),
        ) else {
            return; // no adapter on this machine: nothing to share
        };
        assert!(Arc::ptr_eq(&a, &b));
        let other = std::thread::spawn(|| Gpu::for_this_thread(&AdapterChoice::Auto).ok())
            .join()
            .unwrap()
            .unwrap();
        assert!(!Arc::ptr_eq(&a, &other));
        let missing = AdapterChoice::Name("no-such-adapter-anywhere".into());
        assert!(Gpu::for_this_thread(&missing).is_err());
        MADE.with_borrow(|made| assert!(made.iter().all(|(c, _)| *c != missing)));
    }
}

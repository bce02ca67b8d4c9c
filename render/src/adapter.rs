//! Adapter selection: the best real GPU, else a CPU adapter from Mesa, or what the user forces.

use crate::error::RenderError;

/// Which adapter to use.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum AdapterChoice {
    /// The most capable adapter found (discrete > integrated > virtual > CPU; Vulkan before GL).
    #[default]
    Auto,
    /// Only adapters of this backend (`vulkan` or `gl`).
    Backend(wgpu::Backend),
    /// The first adapter whose name contains this text (case-insensitive).
    Name(String),
}

impl AdapterChoice {
    /// The choice in `SKYTRACK_ADAPTER`, or `Auto`.
    pub fn from_env() -> Self {
        std::env::var("SKYTRACK_ADAPTER")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or_default()
    }
}

impl std::str::FromStr for AdapterChoice {
    type Err = String;
    /// `auto`, `vulkan`, `gl`, or part of an adapter's name (e.g. `llvmpipe`).
    fn from_str(s: &str) -> Result<Self, String> {
        let t = s.trim();
        match t.to_ascii_lowercase().as_str() {
            "" | "auto" => Ok(AdapterChoice::Auto),
            "vulkan" | "vk" => Ok(AdapterChoice::Backend(wgpu::Backend::Vulkan)),
            "gl" | "gles" | "opengl" => Ok(AdapterChoice::Backend(wgpu::Backend::Gl)),
            _ => Ok(AdapterChoice::Name(t.to_string())),
        }
    }
}

impl std::fmt::Display for AdapterChoice {
    /// As `--adapter` spells it: `auto`, `vulkan`, `gl`, or the name's part in quotes.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AdapterChoice::Auto => write!(f, "`auto`"),
            AdapterChoice::Backend(b) => write!(f, "`{}`", b.to_str()),
            AdapterChoice::Name(n) => write!(f, "{n:?}"),
        }
    }
}

/// What the renderer runs on (goes into `summary.json`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AdapterReport {
    /// Adapter name, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)".
    pub name: String,
    /// Backend, e.g. "vulkan" or "gl".
    pub backend: String,
    /// Device type, e.g. "Cpu" or "DiscreteGpu".
    pub device_type: String,
    /// Driver and driver info as reported.
    pub driver: String,
}

impl AdapterReport {
    pub(crate) fn of(info: &wgpu::AdapterInfo) -> Self {
        Self {
            name: info.name.clone(),
            backend: info.backend.to_str().to_string(),
            device_type: format!("{:?}", info.device_type),
            driver: format!("{} {}", info.driver, info.driver_info)
                .trim()
                .to_string(),
        }
    }
}

fn rank(info: &wgpu::AdapterInfo) -> (u8, u8) {
    let device = match info.device_type {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    };
    let backend = match info.backend {
        wgpu::Backend::Vulkan | wgpu::Backend::Metal | wgpu::Backend::Dx12 => 0,
        _ => 1,
    };
    (device, backend)
}

/// The instances made so far, by the backends they search: made once each and kept for the
/// life of the process. Creating and destroying instances on several threads at once — each
/// loads and unloads the drivers (the Vulkan loader's ICDs, EGL) — corrupted the heap now and
/// then (about one 2-thread rendered study in 15 aborted at exit); one instance per backend set,
/// made under this lock, never is.
static INSTANCES: std::sync::Mutex<Vec<(wgpu::Backends, wgpu::Instance)>> =
    std::sync::Mutex::new(Vec::new());

/// Runs `f` on the process's instance for `choice` (made on first use), holding the lock that
/// serialises driver set-up across threads.
pub(crate) fn with_instance<T>(
    choice: &AdapterChoice,
    f: impl FnOnce(&wgpu::Instance) -> T,
) -> Result<T, RenderError> {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    if let AdapterChoice::Backend(b) = choice {
        desc.backends = wgpu::Backends::from(*b);
    }
    let mut instances = INSTANCES.lock().map_err(|_| RenderError::Poisoned)?;
    let at = match instances.iter().position(|(b, _)| *b == desc.backends) {
        Some(at) => at,
        None => {
            instances.push((desc.backends, wgpu::Instance::new(desc)));
            instances.len() - 1
        }
    };
    Ok(f(&instances[at].1))
}

/// The chosen adapter on `instance`. `WGPU_BACKEND` (e.g. `gl`, `vulkan`) restricts the
/// backends searched, as wgpu documents.
pub(crate) fn select(
    instance: &wgpu::Instance,
    choice: &AdapterChoice,
) -> Result<wgpu::Adapter, RenderError> {
    let mut adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
    let found: Vec<String> = adapters
        .iter()
        .map(|a| {
            let i = a.get_info();
            format!("{} ({})", i.name, i.backend.to_str())
        })
        .collect();
    adapters.retain(|a| {
        let info = a.get_info();
        match choice {
            AdapterChoice::Auto => true,
            AdapterChoice::Backend(b) => info.backend == *b,
            AdapterChoice::Name(n) => info.name.to_lowercase().contains(&n.to_lowercase()),
        }
    });
    adapters.sort_by_key(|a| rank(&a.get_info()));
    match adapters.into_iter().next() {
        Some(a) => Ok(a),
        None if found.is_empty() => Err(RenderError::NoAdapter {
            wanted: choice.to_string(),
        }),
        None => Err(RenderError::NoMatch {
            wanted: choice.to_string(),
            found,
        }),
    }
}

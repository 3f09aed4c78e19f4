//! Which burn backend runs the network (Section 5.1's inference, here on the user's machine):
//! the pure-Rust CPU backend (burn's `flex`) always, and wgpu (WebGPU in the browser, Vulkan,
//! Metal or DX12 natively) with the `wgpu` feature. In burn 0.22 the backend travels in the
//! [`Device`], so the network code is the same for all of them.

use std::fmt;
use std::str::FromStr;

use burn::tensor::Device;

use crate::{Error, Result};

/// The caller's choice of backend (CLI `--backend`, JS option `backend`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Backend {
    /// burn's pure-Rust CPU backend (flex).
    Cpu,
    /// burn-wgpu: WebGPU in the browser, the platform's GPU API natively.
    Wgpu,
    /// wgpu when an adapter exists, else the CPU.
    #[default]
    Auto,
}

impl FromStr for Backend {
    type Err = Error;

    fn from_str(s: &str) -> Result<Backend> {
        match s {
            "cpu" => Ok(Backend::Cpu),
            "wgpu" | "gpu" | "webgpu" => Ok(Backend::Wgpu),
            "auto" => Ok(Backend::Auto),
            other => Err(Error::InvalidOption(format!(
                "backend must be cpu, wgpu or auto, not {other:?}"
            ))),
        }
    }
}

/// The backend a [`ModelDevice`] actually runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BackendKind {
    /// burn-flex on the CPU.
    Cpu,
    /// burn-wgpu.
    Wgpu,
}

impl BackendKind {
    /// `"cpu"` or `"wgpu"`, as reported by the pipeline.
    pub fn name(self) -> &'static str {
        match self {
            BackendKind::Cpu => "cpu",
            BackendKind::Wgpu => "wgpu",
        }
    }
}

impl fmt::Display for BackendKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A burn device and the backend behind it.
#[derive(Debug, Clone)]
pub struct ModelDevice {
    /// The burn device every tensor of the network lives on.
    pub device: Device,
    /// Which backend that is.
    pub kind: BackendKind,
}

impl ModelDevice {
    /// The CPU backend: always available.
    pub fn cpu() -> ModelDevice {
        ModelDevice {
            device: Device::flex(),
            kind: BackendKind::Cpu,
        }
    }

    /// The device for `choice`, initialising wgpu once per process (native only: the browser
    /// needs [`ModelDevice::select_async`]). `Wgpu` errors when no adapter exists or the
    /// build lacks the `wgpu` feature. `Auto` takes a hardware GPU only: a software adapter
    /// (lavapipe, SwiftShader) runs the network far slower than the CPU backend, so `Auto`
    /// then falls back to the CPU, as it does without any adapter.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn select(choice: Backend) -> Result<ModelDevice> {
        match choice {
            Backend::Cpu => Ok(ModelDevice::cpu()),
            Backend::Wgpu => gpu::native(),
            Backend::Auto => Ok(gpu::hardware().unwrap_or_else(ModelDevice::cpu)),
        }
    }

    /// The device for `choice` on any target; in the browser WebGPU is initialised
    /// asynchronously, once, and only when `navigator.gpu` exists (touching wgpu without it
    /// would abort the wasm instance). `Auto` skips software adapters, as in
    /// [`ModelDevice::select`] (in the browser: an adapter with `isFallbackAdapter`).
    pub async fn select_async(choice: Backend) -> Result<ModelDevice> {
        match choice {
            Backend::Cpu => Ok(ModelDevice::cpu()),
            Backend::Wgpu => gpu::any().await,
            Backend::Auto => Ok(gpu::any_hardware().await.unwrap_or_else(ModelDevice::cpu)),
        }
    }
}

#[cfg(not(feature = "wgpu"))]
mod gpu {
    use super::ModelDevice;
    use crate::{Error, Result};

    fn missing() -> Error {
        Error::Model("this build has no wgpu backend (cargo feature `wgpu`)".into())
    }

    #[cfg(not(target_arch = "wasm32"))]
    pub(super) fn native() -> Result<ModelDevice> {
        Err(missing())
    }

    #[cfg(not(target_arch = "wasm32"))]
    pub(super) fn hardware() -> Option<ModelDevice> {
        None
    }

    pub(super) async fn any() -> Result<ModelDevice> {
        Err(missing())
    }

    pub(super) async fn any_hardware() -> Option<ModelDevice> {
        None
    }
}

#[cfg(all(feature = "wgpu", not(target_arch = "wasm32")))]
mod gpu {
    use std::sync::OnceLock;

    use burn::tensor::{Device, DeviceKind};

    use super::{BackendKind, ModelDevice};
    use crate::{Error, Result};

    /// burn refuses a second initialisation of the same runtime: keep the first outcome.
    static DEVICE: OnceLock<std::result::Result<Device, String>> = OnceLock::new();

    pub(super) fn native() -> Result<ModelDevice> {
        let device = DEVICE
            .get_or_init(|| Device::wgpu_options().init().map_err(|e| e.to_string()))
            .clone()
            .map_err(|e| Error::Model(format!("no wgpu adapter: {e}")))?;
        Ok(ModelDevice {
            device,
            kind: BackendKind::Wgpu,
        })
    }

    /// A hardware GPU (discrete, integrated or virtual, in that order), found once.
    pub(super) fn hardware() -> Option<ModelDevice> {
        static HARDWARE: OnceLock<Option<Device>> = OnceLock::new();
        let device = HARDWARE.get_or_init(|| {
            [
                DeviceKind::DiscreteGpu(0),
                DeviceKind::IntegratedGpu(0),
                DeviceKind::VirtualGpu(0),
            ]
            .into_iter()
            .find_map(|kind| Device::wgpu_options().device_kind(kind).init().ok())
        });
        device.clone().map(|device| ModelDevice {
            device,
            kind: BackendKind::Wgpu,
        })
    }

    pub(super) async fn any() -> Result<ModelDevice> {
        native()
    }

    pub(super) async fn any_hardware() -> Option<ModelDevice> {
        hardware()
    }
}

#[cfg(all(feature = "wgpu", target_arch = "wasm32"))]
mod gpu {
    use std::cell::{Cell, RefCell};

    use burn::tensor::Device;

    use super::{BackendKind, ModelDevice};
    use crate::{Error, Result};

    thread_local! {
        static DEVICE: RefCell<Option<std::result::Result<Device, String>>> =
            const { RefCell::new(None) };
        static FALLBACK: Cell<Option<Option<bool>>> = const { Cell::new(None) };
    }

    fn has_webgpu() -> bool {
        let global = js_sys::global();
        js_sys::Reflect::get(&global, &"navigator".into())
            .ok()
            .filter(|n| !n.is_undefined() && !n.is_null())
            .and_then(|n| js_sys::Reflect::get(&n, &"gpu".into()).ok())
            .is_some_and(|g| !g.is_undefined() && !g.is_null())
    }

    pub(super) async fn any() -> Result<ModelDevice> {
        let cached = DEVICE.with(|d| d.borrow().clone());
        let outcome = match cached {
            Some(outcome) => outcome,
            None => {
                let outcome = if has_webgpu() {
                    Device::wgpu_options()
                        .init_async()
                        .await
                        .map_err(|e| e.to_string())
                } else {
                    Err("navigator.gpu is missing (no WebGPU in this environment)".into())
                };
                DEVICE.with(|d| *d.borrow_mut() = Some(outcome.clone()));
                outcome
            }
        };
        let device = outcome.map_err(|e| Error::Model(format!("no WebGPU adapter: {e}")))?;
        Ok(ModelDevice {
            device,
            kind: BackendKind::Wgpu,
        })
    }

    /// WebGPU unless the browser's adapter is a software fallback (`isFallbackAdapter`:
    /// SwiftShader in a GPU-less Chromium), where the wasm CPU backend is faster.
    pub(super) async fn any_hardware() -> Option<ModelDevice> {
        if !has_webgpu() || fallback_adapter().await.unwrap_or(true) {
            return None;
        }
        any().await.ok()
    }

    /// Whether `navigator.gpu.requestAdapter()` gives a fallback adapter; `None` when there
    /// is none or the question cannot be asked. Asked once per page or worker (the adapter
    /// does not change while it runs): every later `auto` run reads the answer.
    async fn fallback_adapter() -> Option<bool> {
        if let Some(known) = FALLBACK.get() {
            return known;
        }
        let found = ask_fallback_adapter().await;
        FALLBACK.set(Some(found));
        found
    }

    async fn ask_fallback_adapter() -> Option<bool> {
        use js_sys::{Function, Promise, Reflect};
        use wasm_bindgen::JsCast;
        let get = |v: &wasm_bindgen::JsValue, key: &str| Reflect::get(v, &key.into()).ok();
        let navigator = get(&js_sys::global(), "navigator")?;
        let gpu = get(&navigator, "gpu")?;
        let request: Function = get(&gpu, "requestAdapter")?.dyn_into().ok()?;
        let promise: Promise = request.call0(&gpu).ok()?.dyn_into().ok()?;
        let adapter = wasm_bindgen_futures::JsFuture::from(promise).await.ok()?;
        if adapter.is_null() || adapter.is_undefined() {
            return None;
        }
        let flag = get(&adapter, "info")
            .and_then(|info| get(&info, "isFallbackAdapter"))
            .and_then(|f| f.as_bool())
            .or_else(|| get(&adapter, "isFallbackAdapter").and_then(|f| f.as_bool()));
        Some(flag.unwrap_or(false))
    }
}

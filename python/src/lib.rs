//! avplug's Python module (`avplug._avplug`): the library's planner,
//! recordings, scenes, simulated episodes, grasp models and experiments,
//! translated to Python and numpy. Nothing here plans, renders or judges:
//! every call goes to the library, and its errors become `avplug.Error`.

use pyo3::prelude::*;

mod arrays;
mod episode;
mod objects;
mod planner;
mod recording;
mod scene;

pyo3::create_exception!(
    _avplug,
    Error,
    pyo3::exceptions::PyValueError,
    "An input avplug refused or an operation that failed, with the library's message."
);

/// The library's error as `avplug.Error` (a `ValueError`), its message as the library words it.
pub(crate) fn to_py(e: avplug::Error) -> PyErr {
    Error::new_err(e.to_string())
}

/// `avplug.Error` with `message`.
pub(crate) fn error(message: impl Into<String>) -> PyErr {
    Error::new_err(message.into())
}

/// A serde value as the Python object its JSON reads as (dicts, lists, numbers).
pub(crate) fn to_python<'py>(py: Python<'py>, value: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| error(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// A Python object (a dict, list, number) as the serde value of type `T`,
/// through JSON; `what` names it in errors.
pub(crate) fn from_python<T: serde::de::DeserializeOwned>(value: &Bound<'_, PyAny>, what: &str) -> PyResult<T> {
    let text: String = value.py().import("json")?.call_method1("dumps", (value,))?.extract()?;
    serde_json::from_str(&text).map_err(|e| error(format!("invalid {what}: {e}")))
}

/// The `native` or `pure` backends, or the build's default.
pub(crate) fn backend_choice(name: Option<&str>) -> PyResult<avplug::backends::BackendChoice> {
    match name {
        None => Ok(avplug::backends::BackendChoice::default()),
        Some(n) => named(n),
    }
}

/// A named option (`T::from_str`), its error as `avplug.Error`.
pub(crate) fn named<T: std::str::FromStr<Err = avplug::Error>>(text: &str) -> PyResult<T> {
    text.parse().map_err(to_py)
}

#[pymodule]
fn _avplug(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("Error", m.py().get_type::<Error>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("NATIVE", cfg!(feature = "native"))?;
    planner::register(m)?;
    recording::register(m)?;
    scene::register(m)?;
    episode::register(m)?;
    objects::register(m)?;
    Ok(())
}

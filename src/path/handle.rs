//! How a controller holds its path: borrowed for a scope, or shared and owned.

use super::Path;
use std::sync::Arc;

/// A path as a [`crate::Controller`] holds it. Borrowed (`&path`), the controller lives within the
/// path's scope; shared (`Arc::new(path)`), the controller owns a handle and is `'static`, so it
/// can be stored in a struct, returned and sent to another thread. Both read the same path.
///
/// ```
/// use mpcc::{Controller, ControllerSettings, Discretisation, PlantParams};
/// use mpcc::path::Line;
/// use std::sync::Arc;
///
/// struct Axis {
///     controller: Controller<'static>, // owns its contour: no outer scope, no leak
/// }
/// let path = Arc::new(Line::new([0.0, 0.0], [20.0, 10.0])?);
/// let model = PlantParams::table_ii().model(Discretisation::Zoh);
/// let axis = Axis { controller: Controller::new(path, model, ControllerSettings::paper(10.0, 10.0, 0.22))? };
/// let moved = std::thread::spawn(move || axis.controller.path().length()).join().unwrap();
/// assert!((moved - 500f64.sqrt()).abs() < 1e-12);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub enum PathRef<'a> {
    /// A path the caller keeps.
    Borrowed(&'a dyn Path),
    /// A path shared by reference count; the controller keeps it alive.
    Shared(Arc<dyn Path>),
}

impl<'a> std::ops::Deref for PathRef<'a> {
    type Target = dyn Path + 'a;

    fn deref(&self) -> &(dyn Path + 'a) {
        match self {
            PathRef::Borrowed(p) => *p,
            PathRef::Shared(p) => p.as_ref(),
        }
    }
}

impl<'a, T: Path + 'a> From<&'a T> for PathRef<'a> {
    fn from(path: &'a T) -> Self {
        PathRef::Borrowed(path)
    }
}

impl<'a> From<&'a dyn Path> for PathRef<'a> {
    fn from(path: &'a dyn Path) -> Self {
        PathRef::Borrowed(path)
    }
}

impl<T: Path + 'static> From<Arc<T>> for PathRef<'static> {
    fn from(path: Arc<T>) -> Self {
        PathRef::Shared(path)
    }
}

impl From<Arc<dyn Path>> for PathRef<'static> {
    fn from(path: Arc<dyn Path>) -> Self {
        PathRef::Shared(path)
    }
}

impl From<Box<dyn Path>> for PathRef<'static> {
    fn from(path: Box<dyn Path>) -> Self {
        PathRef::Shared(path.into())
    }
}

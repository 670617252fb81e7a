//! Registries of live handles. A handle is an opaque id (never a pointer we dereference),
//! unique for the life of the process, so a freed handle stays invalid forever and a handle
//! of one type is unknown to the registry of another. Each object sits behind its own mutex:
//! a second thread using the same handle concurrently gets `KPS_ERROR_BUSY`.

use super::guard::FfiError;
use super::status::KpsStatus;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, TryLockError};

static NEXT_ID: AtomicUsize = AtomicUsize::new(1);

pub(crate) struct Registry<T> {
    type_name: &'static str,
    map: Mutex<BTreeMap<usize, Arc<Mutex<T>>>>,
}

impl<T> Registry<T> {
    pub const fn new(type_name: &'static str) -> Self {
        Registry {
            type_name,
            map: Mutex::new(BTreeMap::new()),
        }
    }

    fn map(&self) -> std::sync::MutexGuard<'_, BTreeMap<usize, Arc<Mutex<T>>>> {
        // The map is only inserted into / removed from; a poisoned lock still holds a valid map.
        self.map.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Register an object; returns its handle value (16-byte aligned-looking, never 0).
    pub fn insert(&self, obj: T) -> usize {
        let id = NEXT_ID.fetch_add(1, Ordering::Relaxed) << 4;
        self.map().insert(id, Arc::new(Mutex::new(obj)));
        id
    }

    /// Remove a handle. NULL (0) is a no-op; an unknown handle is an error; a handle in use
    /// (by another thread, or by the call whose callback is asking) is KPS_ERROR_BUSY and stays
    /// valid.
    pub fn remove(&self, id: usize) -> Result<(), FfiError> {
        if id == 0 {
            return Ok(());
        }
        let mut map = self.map();
        let Some(obj) = map.get(&id) else {
            return Err(self.invalid(id));
        };
        if let Err(TryLockError::WouldBlock) = obj.try_lock() {
            return Err(FfiError::new(
                KpsStatus::KPS_ERROR_BUSY,
                format!(
                    "the {} is in use (by another thread or by the call running this callback); it was not freed",
                    self.type_name
                ),
            ));
        }
        map.remove(&id);
        Ok(())
    }

    fn invalid(&self, id: usize) -> FfiError {
        FfiError::new(
            KpsStatus::KPS_ERROR_INVALID_HANDLE,
            format!(
                "{:#x} is not a live {} handle (freed, of another type, or never created)",
                id, self.type_name
            ),
        )
    }

    fn get(&self, id: usize, name: &str) -> Result<Arc<Mutex<T>>, FfiError> {
        if id == 0 {
            return Err(FfiError::null(name));
        }
        self.map().get(&id).cloned().ok_or_else(|| self.invalid(id))
    }

    /// Run `f` with exclusive access to the object, or fail with BUSY if another thread has it.
    pub fn with<R>(
        &self,
        id: usize,
        name: &str,
        f: impl FnOnce(&mut T) -> Result<R, FfiError>,
    ) -> Result<R, FfiError> {
        let obj = self.get(id, name)?;
        let mut guard = match obj.try_lock() {
            Ok(g) => g,
            // A panic inside an earlier call: mutations are committed only at their end, so the
            // object still holds its last good state.
            Err(TryLockError::Poisoned(p)) => p.into_inner(),
            Err(TryLockError::WouldBlock) => {
                return Err(FfiError::new(
                    KpsStatus::KPS_ERROR_BUSY,
                    format!("{name}: the {} is in use by another thread", self.type_name),
                ))
            }
        };
        f(&mut guard)
    }
}

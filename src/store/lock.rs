//! The lock of an output folder, so that two runs never write one folder
//! at once: exclusive for a run or merge (they reduce and write the
//! manifest), shared for the shards of a sharded run, which write only
//! content-addressed job results by atomic rename and so may run at once,
//! but never during a run or merge.

use std::fs::{self, File};
use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};

/// How a lock is held.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    Exclusive,
    Shared,
}

/// Takes the lock at `path` (of output folder `dir`, named in errors), or
/// says who holds it. An exclusive holder writes its pid into the file.
pub fn lock(path: &Path, dir: &Path, access: Access) -> Result<File> {
    if let Some(parent) = path.parent() {
        fs::create_dir_all(parent)
            .map_err(|e| Error::io(format!("creating {}", parent.display()), e))?;
    }
    let mut f = fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .read(true)
        .write(true)
        .open(path)
        .map_err(|e| Error::io(format!("opening {}", path.display()), e))?;
    let shared = access == Access::Shared;
    let taken = if shared {
        f.try_lock_shared()
    } else {
        f.try_lock()
    };
    match taken {
        Ok(()) if shared => Ok(f),
        Ok(()) => {
            let _ = f.set_len(0);
            let _ = writeln!(f, "pid {}", std::process::id());
            Ok(f)
        }
        // Some cluster filesystems (Lustre without `-o flock`) have no
        // locks; a shard's writes are atomic renames, so it may go on.
        Err(fs::TryLockError::Error(e))
            if shared && e.kind() == std::io::ErrorKind::Unsupported =>
        {
            eprintln!(
                "warning: {} cannot be locked on this filesystem ({e}); do not run `run` or `merge` on {} while shards run",
                path.display(),
                dir.display()
            );
            Ok(f)
        }
        Err(fs::TryLockError::WouldBlock) => {
            let holder = fs::read_to_string(path)
                .unwrap_or_default()
                .trim()
                .to_string();
            Err(Error::Busy {
                dir: dir.to_path_buf(),
                holder: if holder.is_empty() {
                    "another process".into()
                } else {
                    holder
                },
            })
        }
        Err(fs::TryLockError::Error(e)) => Err(Error::io(format!("locking {}", path.display()), e)),
    }
}

//! Writing output files so that a failure leaves nothing half-written: the contents go to a
//! temporary file beside the target, which is renamed over it only once complete (a rename within
//! one directory is atomic on the file systems this runs on). An earlier good file stays intact
//! until then.
//!
//! ```
//! let dir = std::env::temp_dir().join(format!("mpcc-io-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let file = dir.join("out.csv");
//! mpcc::io::write_atomic(&file, b"k,t\n")?;
//! assert_eq!(std::fs::read_to_string(&file).unwrap(), "k,t\n");
//! // a target inside a missing folder is an error naming the file, and no temporary remains
//! assert!(mpcc::io::write_atomic(&dir.join("missing/out.csv"), b"x").is_err());
//! # std::fs::remove_dir_all(&dir).unwrap();
//! # Ok::<(), mpcc::error::FormatError>(())
//! ```

use crate::error::FormatError;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The temporary file beside `file` that [`write_atomic`] and [`with_temporary`] use.
fn temporary(file: &Path) -> PathBuf {
    let name = file.file_name().map_or("out".into(), |n| n.to_string_lossy().to_string());
    file.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

fn error(file: &Path, e: impl std::fmt::Display) -> FormatError {
    FormatError::new(file.display().to_string(), e.to_string())
}

/// Writes `contents` to `file` atomically (temporary file, flush, rename).
pub fn write_atomic(file: &Path, contents: &[u8]) -> Result<(), FormatError> {
    with_temporary(file, |tmp| {
        let mut f = std::fs::File::create(tmp).map_err(|e| error(file, e))?;
        f.write_all(contents).and_then(|_| f.sync_all()).map_err(|e| error(file, e))
    })
}

/// Lets `write` produce the file at a temporary path, then renames it to `file`; on any failure
/// the temporary is removed and `file` is left as it was.
pub fn with_temporary(file: &Path, write: impl FnOnce(&Path) -> Result<(), FormatError>) -> Result<(), FormatError> {
    if file.is_dir() {
        return Err(error(file, "is a directory, not a file"));
    }
    let tmp = temporary(file);
    let result = write(&tmp).and_then(|_| std::fs::rename(&tmp, file).map_err(|e| error(file, e)));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Makes `dir` (and its parents) a directory to write into: an error naming it if it is a file.
pub fn output_dir(dir: &Path) -> Result<(), FormatError> {
    if dir.exists() && !dir.is_dir() {
        return Err(error(dir, "exists and is not a directory (--out names a folder)"));
    }
    std::fs::create_dir_all(dir).map_err(|e| error(dir, e))
}

/// The largest configuration file read, bytes: a configuration is a few kB; 100 000 waypoints
/// inline are ~5 MB.
pub const MAX_CONFIG_BYTES: u64 = 64 << 20;

/// The largest trajectory or vector file read, bytes: a golden CSV row is ~400 bytes, so 1 GiB
/// holds ~2.5 million rows (45 minutes at 1 kHz).
pub const MAX_DATA_BYTES: u64 = 1 << 30;

/// Reads the UTF-8 text of `path`, at most `limit` bytes: a larger file (or an endless one,
/// `/dev/zero`) is an error naming it and the limit, not an exhausted memory.
pub fn read_text(path: &Path, limit: u64) -> Result<String, FormatError> {
    use std::io::Read;
    let name = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|e| FormatError::new(name.clone(), e.to_string()))?;
    let mut bytes = Vec::new();
    file.take(limit + 1).read_to_end(&mut bytes).map_err(|e| FormatError::new(name.clone(), e.to_string()))?;
    if bytes.len() as u64 > limit {
        return Err(FormatError::new(name, format!("larger than {limit} bytes, the most this file is read to")));
    }
    String::from_utf8(bytes).map_err(|e| FormatError::new(name, format!("not UTF-8 text: {e}")))
}

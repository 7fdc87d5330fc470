//! Files written whole or not at all.

use std::io::Write;
use std::path::Path;

/// Writes a file atomically: a temporary file beside it, then a rename, so that a reader
/// (or a run interrupted halfway) never sees a half-written file.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> std::io::Result<()> {
    // `rows.csv` -> `rows.csv.tmp`: distinct for files that share a stem (table.md, table.tex).
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".tmp");
    let tmp = path.with_file_name(name);
    {
        let mut f = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        write(&mut f)?;
        f.into_inner()?.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

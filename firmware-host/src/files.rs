//! Input files a host reads: never beyond a budget, whatever they are.

use canid_shared::mesh_table::{MeshTable, MAX_TABLE_BYTES};
use canid_shared::SharedError;
use std::path::{Path, PathBuf};

/// Reads the file at `path`, refusing one longer than `budget` bytes
/// (`ErrorKind::FileTooLarge`) after reading at most one byte past it: an
/// input file is never read beyond its budget, whatever it is (a device
/// such as /dev/zero, a huge file).
pub fn read_bounded(path: &Path, budget: usize) -> std::io::Result<Vec<u8>> {
    use std::io::Read as _;
    let mut bytes = Vec::new();
    std::fs::File::open(path)?
        .take(budget as u64 + 1)
        .read_to_end(&mut bytes)?;
    if bytes.len() > budget {
        return Err(std::io::Error::new(
            std::io::ErrorKind::FileTooLarge,
            format!("larger than its budget of {budget} bytes"),
        ));
    }
    Ok(bytes)
}

/// Reads a mesh table file, no longer than the longest valid table
/// ([`MAX_TABLE_BYTES`]).
pub fn read_table_file(path: &Path) -> std::io::Result<Vec<u8>> {
    read_bounded(path, MAX_TABLE_BYTES)
}

/// Parses a mesh table kept for the rest of the process (a host loads one
/// table and keeps it, as a board keeps it in flash).
pub fn keep_table(bytes: Vec<u8>) -> Result<MeshTable<'static>, SharedError> {
    let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
    MeshTable::parse(bytes)
}

/// Where a committed input file (a limit-cycle file, a mesh table) named
/// by its path in the workspace is: under `CANID_DATA_DIR` when that is
/// set (an installed copy of the data), else in the workspace these
/// programs were built from. A default path resolved here reads the same
/// file from whatever folder a program is started in; a path the user
/// gives is taken as given, relative to the current folder.
pub fn workspace_file(relative: &str) -> PathBuf {
    match std::env::var_os("CANID_DATA_DIR") {
        Some(dir) if !dir.is_empty() => PathBuf::from(dir).join(relative),
        _ => Path::new(env!("CARGO_MANIFEST_DIR"))
            .parent()
            .unwrap_or(Path::new("."))
            .join(relative),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_default_path_names_the_workspace_file() {
        let table = workspace_file("mesh-tables/tables/canid8.mesh");
        assert!(table.is_absolute(), "{}", table.display());
        assert!(table.is_file(), "{} is not there", table.display());
    }

    #[test]
    fn reading_stops_one_byte_past_the_budget() {
        let e = read_bounded(Path::new("/dev/zero"), 1000).unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::FileTooLarge);
    }
}

//! The run's input files: the mesh table the firmware plans with (the
//! limit cycles are read in [`crate::cycles`]).

use crate::SimError;
use canid_firmware_host::{keep_table, read_table_file};
use canid_shared::mesh_table::MeshTable;
use std::path::Path;

/// Reads a mesh table for the lifetime of the process (a tool loads one
/// table and keeps it, as a board keeps it in flash). No more than the
/// longest valid table is read.
pub fn load_table(path: &Path) -> Result<MeshTable<'static>, SimError> {
    let bytes = read_table_file(path).map_err(|source| SimError::Read {
        path: path.into(),
        source,
        hint: "make it with `cargo run --release -p canid-mesh-tables -- mesh`",
    })?;
    keep_table(bytes).map_err(|source| SimError::Table {
        path: path.into(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::error::Error as _;

    #[test]
    fn a_missing_table_keeps_the_os_error_as_its_source() {
        let e = load_table(Path::new("/nonexistent/canid.mesh")).unwrap_err();
        assert!(matches!(e, SimError::Read { .. }), "{e:?}");
        let io = e.source().and_then(|s| s.downcast_ref::<std::io::Error>());
        assert_eq!(io.map(|e| e.kind()), Some(std::io::ErrorKind::NotFound));
        assert!(e.to_string().contains("canid-mesh-tables -- mesh"), "{e}");
    }

    #[test]
    fn a_refused_table_keeps_the_reason_as_its_source() {
        let dir = std::env::temp_dir().join(format!("canid-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("short.mesh");
        std::fs::write(&path, b"CANID").unwrap();
        let e = load_table(&path).unwrap_err();
        let reason = e
            .source()
            .and_then(|s| s.downcast_ref::<canid_shared::SharedError>());
        assert_eq!(reason, Some(&canid_shared::SharedError::TableTruncated));
        let _ = std::fs::remove_dir_all(dir);
    }
}

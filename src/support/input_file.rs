//! Reading the files a user hands to tasl, with a size limit per kind of file.
//!
//! Every text file tasl reads (task files, URDFs, MuJoCo scenes, demonstration and recording
//! CSVs, model and parameter JSON) goes through [`read_text`]. A file larger than its kind's
//! limit is refused with a clear error before it is parsed, because the parsers' memory grows
//! with the input (pest's parse of one 50 MB line asks for about 20 GB), and a device such as
//! `/dev/zero` never ends. The limit is checked on the bytes actually read, not only on the size
//! the file system reports, so pipes and devices are bounded too.
//!
//! The limits are far above any real file of each kind (the largest shipped task is a few KB,
//! the largest URDF a few hundred KB, a 10-minute demonstration at 1 kHz about 60 MB); they are
//! documented in docs/cli.md.

use std::io::Read;
use std::path::Path;

/// One mebibyte.
const MIB: u64 = 1 << 20;

/// What a file is, which sets its size limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileKind {
    /// A `.task` file.
    Task,
    /// A URDF, an SRDF or a MuJoCo scene (XML).
    Xml,
    /// A demonstration, recording, trajectory or input CSV.
    Csv,
    /// A learned model, identified parameters or another JSON file.
    Json,
}

impl FileKind {
    /// The largest file of this kind tasl reads, in bytes.
    pub fn limit(self) -> u64 {
        match self {
            FileKind::Task => MIB,
            FileKind::Xml => 64 * MIB,
            FileKind::Csv => 512 * MIB,
            FileKind::Json => 256 * MIB,
        }
    }

    /// What the file is, in the user's words, with its article.
    pub(crate) fn noun(self) -> &'static str {
        match self {
            FileKind::Task => "a task file",
            FileKind::Xml => "an XML file",
            FileKind::Csv => "a CSV file",
            FileKind::Json => "a JSON file",
        }
    }
}

/// Reads a whole text file of the given kind, refusing files over the kind's limit and files
/// that are not UTF-8. The errors are [`std::io::Error`]s (kinds `FileTooLarge` and
/// `InvalidData`) with a message in the user's words, so every caller's existing I/O error
/// carries them with the file name.
pub fn read_text(kind: FileKind, path: impl AsRef<Path>) -> std::io::Result<String> {
    let path = path.as_ref();
    let limit = kind.limit();
    let too_large = || {
        std::io::Error::new(
            std::io::ErrorKind::FileTooLarge,
            format!(
                "larger than {} MiB, the limit for {}",
                limit / MIB,
                kind.noun()
            ),
        )
    };
    let file = std::fs::File::open(path)?;
    let meta = file.metadata()?;
    if meta.is_dir() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::IsADirectory,
            "is a directory, not a file",
        ));
    }
    if meta.is_file() && meta.len() > limit {
        return Err(too_large());
    }
    let mut bytes = Vec::with_capacity(if meta.is_file() {
        meta.len() as usize
    } else {
        0
    });
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(too_large());
    }
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let text = &e.as_bytes()[..at];
        let line = text.iter().filter(|&&b| b == b'\n').count() + 1;
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not UTF-8 text (line {line}, byte {at})"),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_a_small_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.task");
        std::fs::write(&p, "duration 1\n").unwrap();
        assert_eq!(read_text(FileKind::Task, &p).unwrap(), "duration 1\n");
    }

    #[test]
    fn refuses_a_file_over_the_limit_by_its_size() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("big.task");
        std::fs::write(&p, vec![b'#'; (FileKind::Task.limit() + 1) as usize]).unwrap();
        let e = read_text(FileKind::Task, &p).unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::FileTooLarge);
        assert_eq!(
            e.to_string(),
            "larger than 1 MiB, the limit for a task file"
        );
        // Exactly at the limit is read.
        std::fs::write(&p, vec![b'#'; FileKind::Task.limit() as usize]).unwrap();
        assert!(read_text(FileKind::Task, &p).is_ok());
    }

    #[cfg(unix)]
    #[test]
    fn a_device_that_never_ends_is_bounded() {
        // /dev/zero reports a size of 0 and never ends: the bytes read are what is limited.
        let e = read_text(FileKind::Task, "/dev/zero").unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::FileTooLarge);
    }

    #[test]
    fn names_the_line_of_invalid_utf8() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bad.csv");
        std::fs::write(&p, b"t,x\n0,1\n0.1,\xff\n").unwrap();
        let e = read_text(FileKind::Csv, &p).unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::InvalidData);
        assert_eq!(e.to_string(), "not UTF-8 text (line 3, byte 12)");
    }

    #[test]
    fn a_directory_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let e = read_text(FileKind::Json, dir.path()).unwrap_err();
        assert_eq!(e.to_string(), "is a directory, not a file");
    }
}

//! Where a bag's messages are stored: MCAP files (read with the `mcap`
//! crate) or rosbag2's sqlite3 files (`.db3`, read with `rusqlite`), either
//! kind maybe compressed whole (`.mcap.zstd`, `.db3.zstd`: rosbag2's file
//! compression mode, decompressed in memory) and its messages maybe
//! compressed one by one (the message mode: each payload a zstd frame).

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use rusqlite::{Connection, OpenFlags};

use crate::{Error, Result};

/// A storage plugin of rosbag2.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Storage {
    /// `mcap`, the default since Iron.
    Mcap,
    /// `sqlite3` (`.db3`), the default of Foxy, Galactic and Humble.
    Sqlite,
}

impl Storage {
    /// rosbag2's `storage_identifier`.
    fn identifier(self) -> &'static str {
        match self {
            Storage::Mcap => "mcap",
            Storage::Sqlite => "sqlite3",
        }
    }
}

/// One storage file of a bag.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(super) struct StorageFile {
    pub path: PathBuf,
    pub storage: Storage,
    /// Compressed whole with zstd (rosbag2's `compression_mode: file`).
    pub zstd_file: bool,
}

/// The storage kind of a file's name, if it is one of rosbag2's.
fn storage_of(path: &Path) -> Option<(Storage, bool)> {
    let name = path.file_name()?.to_string_lossy().to_ascii_lowercase();
    let (name, zstd_file) = match name.strip_suffix(".zstd") {
        Some(inner) => (inner.to_string(), true),
        None => (name, false),
    };
    if name.ends_with(".mcap") {
        Some((Storage::Mcap, zstd_file))
    } else if name.ends_with(".db3") {
        Some((Storage::Sqlite, zstd_file))
    } else {
        None
    }
}

/// The value of metadata.yaml's `storage_identifier:` line, if any.
fn storage_identifier(folder: &Path) -> Option<String> {
    let text = std::fs::read_to_string(folder.join("metadata.yaml")).ok()?;
    text.lines().find_map(|line| {
        let value = line.trim().strip_prefix("storage_identifier:")?;
        Some(value.trim().trim_matches(|c| c == '"' || c == '\'').to_string())
    })
}

/// The storage files of a bag: the file itself, or a rosbag2 folder's files
/// in split order (`name_0.db3`, `name_1.db3`, ..., `name_10.db3`).
pub(super) fn bag_files(path: &Path) -> Result<Vec<StorageFile>> {
    if path.is_file() {
        let (storage, zstd_file) = storage_of(path).ok_or_else(|| {
            Error::bad_file(path, "is not a ROS 2 bag file (.mcap or .db3, maybe compressed whole as .zstd)")
        })?;
        return Ok(vec![StorageFile { path: path.to_path_buf(), storage, zstd_file }]);
    }
    let entries = std::fs::read_dir(path).map_err(|e| Error::io(path, e))?;
    let mut files = Vec::new();
    let mut others = Vec::new();
    for entry in entries {
        let p = entry.map_err(|e| Error::io(path, e))?.path();
        match storage_of(&p) {
            Some((storage, zstd_file)) if p.is_file() => files.push(StorageFile { path: p, storage, zstd_file }),
            _ => others.push(p.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default()),
        }
    }
    if files.is_empty() {
        others.sort();
        let held = if others.is_empty() { "nothing".to_string() } else { others.join(", ") };
        return Err(Error::bad_file(
            path,
            format!(
                "holds no bag storage file (.mcap or .db3), only {held}: copy the bag's storage files beside its metadata.yaml"
            ),
        ));
    }
    let has = |s: Storage| files.iter().any(|f| f.storage == s);
    if has(Storage::Mcap) && has(Storage::Sqlite) {
        let identifier = storage_identifier(path);
        let chosen =
            [Storage::Mcap, Storage::Sqlite].into_iter().find(|s| identifier.as_deref() == Some(s.identifier()));
        let Some(chosen) = chosen else {
            return Err(Error::bad_file(
                path,
                "holds both .mcap and .db3 files and its metadata.yaml names neither as storage_identifier: keep one bag's files in the folder",
            ));
        };
        files.retain(|f| f.storage == chosen);
    }
    // Split index as a number, so that _10 follows _9.
    let split = |f: &StorageFile| {
        let name = f.path.file_name().map(|s| s.to_string_lossy().to_string()).unwrap_or_default();
        let stem = name.split('.').next().unwrap_or_default().to_string();
        let index = stem.rsplit_once('_').and_then(|(_, n)| n.parse::<u64>().ok());
        (index, stem, name)
    };
    files.sort_by_key(split);
    Ok(files)
}

/// One stored message, its payload uncompressed.
pub(super) struct StoredMessage<'a> {
    /// The storage file.
    pub file: &'a Path,
    pub topic: &'a str,
    /// The message type (`sensor_msgs/msg/Image`).
    pub type_name: &'a str,
    /// The serialization format (ROS 2's is `cdr`).
    pub encoding: &'a str,
    /// When it was recorded (ns since the epoch), for error messages.
    pub recorded_ns: u64,
    /// The serialized message.
    pub data: &'a [u8],
}

impl StoredMessage<'_> {
    /// "topic T, message recorded at S s", naming a message in errors.
    pub fn name(&self) -> String {
        format!("topic {}, message recorded at {:.6} s", self.topic, self.recorded_ns as f64 * 1e-9)
    }
}

/// The zstd frame magic number (RFC 8878); a CDR payload starts with its
/// encapsulation kind (`00 00` or `00 01`) instead.
const ZSTD_MAGIC: [u8; 4] = [0x28, 0xB5, 0x2F, 0xFD];

/// A message's payload, decompressed when rosbag2 compressed it alone
/// (`compression_mode: message`).
fn payload<'a>(file: &Path, topic: &str, recorded_ns: u64, data: &'a [u8]) -> Result<Cow<'a, [u8]>> {
    if !data.starts_with(&ZSTD_MAGIC) {
        return Ok(Cow::Borrowed(data));
    }
    zstd::decode_all(data).map(Cow::Owned).map_err(|e| {
        Error::bad_file(
            file,
            format!(
                "topic {topic}, message recorded at {:.6} s: bad zstd-compressed message: {e}",
                recorded_ns as f64 * 1e-9
            ),
        )
    })
}

/// A storage file's bytes, decompressed if it is compressed whole.
fn file_bytes(file: &StorageFile) -> Result<Vec<u8>> {
    let bytes = std::fs::read(&file.path).map_err(|e| Error::io(&file.path, e))?;
    if !file.zstd_file {
        return Ok(bytes);
    }
    zstd::decode_all(bytes.as_slice())
        .map_err(|e| Error::bad_file(&file.path, format!("is not a zstd-compressed bag file: {e}")))
}

/// Hands every message of a type `wanted` accepts, in the files' order, to
/// `sink`.
pub(super) fn for_each_message(
    files: &[StorageFile], wanted: impl Fn(&str) -> bool, mut sink: impl FnMut(&StoredMessage) -> Result<()>,
) -> Result<()> {
    for file in files {
        match file.storage {
            Storage::Mcap => read_mcap(file, &wanted, &mut sink)?,
            Storage::Sqlite => read_sqlite(file, &wanted, &mut sink)?,
        }
    }
    Ok(())
}

fn read_mcap(
    file: &StorageFile, wanted: &impl Fn(&str) -> bool, sink: &mut impl FnMut(&StoredMessage) -> Result<()>,
) -> Result<()> {
    let path = file.path.as_path();
    let bytes = file_bytes(file)?;
    let stream = mcap::MessageStream::new(&bytes).map_err(|e| Error::bad_file(path, format!("not MCAP: {e}")))?;
    for message in stream {
        let message = message.map_err(|e| Error::bad_file(path, format!("bad MCAP record: {e}")))?;
        let channel = &message.channel;
        let Some(schema) = &channel.schema else { continue };
        if !wanted(&schema.name) {
            continue;
        }
        let data = payload(path, &channel.topic, message.log_time, &message.data)?;
        sink(&StoredMessage {
            file: path,
            topic: &channel.topic,
            type_name: &schema.name,
            encoding: &channel.message_encoding,
            recorded_ns: message.log_time,
            data: &data,
        })?;
    }
    Ok(())
}

/// A topic of a sqlite3 bag.
struct SqliteTopic {
    id: i64,
    name: String,
    type_name: String,
    encoding: String,
}

/// Opens a `.db3` read-only (a whole-file-compressed one decompressed into
/// an in-memory database).
fn open_sqlite(file: &StorageFile) -> Result<Connection> {
    let path = file.path.as_path();
    let failed = |e: rusqlite::Error| Error::bad_file(path, format!("cannot be opened as SQLite: {e}"));
    if !file.zstd_file {
        return Connection::open_with_flags(path, OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX)
            .map_err(failed);
    }
    let bytes = file_bytes(file)?;
    let mut connection = Connection::open_in_memory().map_err(failed)?;
    connection.deserialize_read_exact("main", bytes.as_slice(), bytes.len(), true).map_err(failed)?;
    Ok(connection)
}

fn read_sqlite(
    file: &StorageFile, wanted: &impl Fn(&str) -> bool, sink: &mut impl FnMut(&StoredMessage) -> Result<()>,
) -> Result<()> {
    let path = file.path.as_path();
    let connection = open_sqlite(file)?;
    let tables: Vec<String> = connection
        .prepare("SELECT name FROM sqlite_master WHERE type = 'table' ORDER BY name")
        .and_then(|mut s| s.query_map([], |row| row.get(0))?.collect())
        .map_err(|e| {
            Error::bad_file(
                path,
                format!("is not an SQLite database ({e}), as a rosbag2 sqlite3 bag's .db3 files are: check it was copied whole"),
            )
        })?;
    if !(tables.iter().any(|t| t == "topics") && tables.iter().any(|t| t == "messages")) {
        return Err(Error::bad_file(
            path,
            format!(
                "is an SQLite database without rosbag2's topics and messages tables (it has {}): not a rosbag2 sqlite3 bag",
                if tables.is_empty() { "no tables".to_string() } else { format!("tables {}", tables.join(", ")) }
            ),
        ));
    }
    let bad = |e: rusqlite::Error| Error::bad_file(path, format!("bad rosbag2 sqlite3 record: {e}"));
    let topics: Vec<SqliteTopic> = connection
        .prepare("SELECT id, name, type, serialization_format FROM topics")
        .and_then(|mut s| {
            s.query_map([], |row| {
                Ok(SqliteTopic { id: row.get(0)?, name: row.get(1)?, type_name: row.get(2)?, encoding: row.get(3)? })
            })?
            .collect()
        })
        .map_err(bad)?;
    let topics: Vec<SqliteTopic> = topics.into_iter().filter(|t| wanted(&t.type_name)).collect();
    if topics.is_empty() {
        return Ok(());
    }
    // Only the wanted topics' rows: the rest (point clouds, ...) may be most of the file.
    let ids: Vec<String> = topics.iter().map(|t| t.id.to_string()).collect();
    let query = format!(
        "SELECT topic_id, timestamp, data FROM messages WHERE topic_id IN ({}) ORDER BY timestamp, id",
        ids.join(", ")
    );
    let mut statement = connection.prepare(&query).map_err(bad)?;
    let mut rows = statement.query([]).map_err(bad)?;
    while let Some(row) = rows.next().map_err(bad)? {
        let topic_id: i64 = row.get(0).map_err(bad)?;
        let recorded: i64 = row.get(1).map_err(bad)?;
        let data: Vec<u8> = row.get(2).map_err(bad)?;
        let Some(topic) = topics.iter().find(|t| t.id == topic_id) else { continue };
        let recorded_ns = u64::try_from(recorded).unwrap_or(0);
        let data = payload(path, &topic.name, recorded_ns, &data)?;
        sink(&StoredMessage {
            file: path,
            topic: &topic.name,
            type_name: &topic.type_name,
            encoding: &topic.encoding,
            recorded_ns,
            data: &data,
        })?;
    }
    Ok(())
}

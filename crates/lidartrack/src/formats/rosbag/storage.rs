//! rosbag2 storage back-ends: a bag folder's `metadata.yaml` and its storage files (SQLite `.db3`
//! or MCAP) in, raw serialized messages of chosen topics out, in storage order.
//!
//! Both back-ends stream: SQLite rows are fetched in small pages (keyset pagination on
//! `(timestamp, id)`), MCAP records through `mcap`'s sans-io linear reader over a buffered file,
//! so an hours-long bag never sits in memory.

use std::collections::{HashMap, VecDeque};
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::{Error, Result};

/// One topic of a bag, as `metadata.yaml` lists it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicInfo {
    /// Topic name, for example `/velodyne_packets`.
    pub name: String,
    /// Message type, for example `sensor_msgs/msg/PointCloud2`.
    pub type_name: String,
    /// Serialization format (`cdr` for everything ROS 2 writes).
    pub serialization_format: String,
    /// Message count recorded in `metadata.yaml`.
    pub message_count: u64,
}

/// Which storage plugin wrote the bag.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StorageKind {
    /// `sqlite3`: `.db3` files (the default up to Humble).
    Sqlite,
    /// `mcap`: `.mcap` files (the default since Iron).
    Mcap,
}

#[derive(Debug, Deserialize)]
struct MetadataFile {
    rosbag2_bagfile_information: BagInfo,
}

#[derive(Debug, Deserialize)]
struct BagInfo {
    #[serde(default)]
    version: u32,
    storage_identifier: String,
    #[serde(default)]
    topics_with_message_count: Vec<TopicWithCount>,
    #[serde(default)]
    compression_format: String,
    #[serde(default)]
    compression_mode: String,
    #[serde(default)]
    relative_file_paths: Vec<String>,
}

#[derive(Debug, Deserialize)]
struct TopicWithCount {
    topic_metadata: TopicMetadata,
    #[serde(default)]
    message_count: u64,
}

#[derive(Debug, Deserialize)]
struct TopicMetadata {
    name: String,
    #[serde(rename = "type")]
    type_name: String,
    #[serde(default)]
    serialization_format: String,
}

/// A parsed bag folder: its topics and storage files.
#[derive(Debug, Clone)]
pub struct BagMetadata {
    /// The bag folder.
    pub dir: PathBuf,
    /// rosbag2 metadata version.
    pub version: u32,
    /// Storage plugin.
    pub storage: StorageKind,
    /// Topics in `metadata.yaml` order.
    pub topics: Vec<TopicInfo>,
    /// Storage files, in recording order.
    pub files: Vec<PathBuf>,
    /// What in `metadata.yaml` was read with doubt (a newer version than this reader knows),
    /// one line each naming the file.
    pub warnings: Vec<String>,
}

/// The newest rosbag2 metadata version this reader was written against (Jazzy writes 9). A
/// newer one is read with a warning: the fields read here have not changed since version 1.
pub const NEWEST_METADATA_VERSION: u32 = 9;

impl BagMetadata {
    /// Reads `DIR/metadata.yaml`. Also accepts the path of the `metadata.yaml` itself.
    pub fn open(path: &Path) -> Result<Self> {
        let dir = if path.is_file() && path.file_name().is_some_and(|n| n == "metadata.yaml") {
            path.parent().unwrap_or(Path::new(".")).to_path_buf()
        } else {
            path.to_path_buf()
        };
        if !dir.is_dir() {
            return Err(Error::format(
                dir.display().to_string(),
                "not a rosbag2 folder (expected a directory holding metadata.yaml)",
            ));
        }
        let meta_path = dir.join("metadata.yaml");
        let text = crate::error::read_regular_text(&meta_path).map_err(|e| {
            Error::format(
                meta_path.display().to_string(),
                format!("cannot read the bag's metadata.yaml ({e}); a rosbag2 folder needs one (`ros2 bag reindex` can rebuild it)"),
            )
        })?;
        let file: MetadataFile = serde_yaml_ng::from_str(&text).map_err(|e| {
            let loc = match e.location() {
                Some(l) => format!("{}: line {}", meta_path.display(), l.line()),
                None => meta_path.display().to_string(),
            };
            Error::format(loc, format!("corrupt rosbag2 metadata: {e}"))
        })?;
        let info = file.rosbag2_bagfile_information;
        let storage = match info.storage_identifier.as_str() {
            "sqlite3" => StorageKind::Sqlite,
            "mcap" => StorageKind::Mcap,
            other => {
                return Err(Error::format(
                    meta_path.display().to_string(),
                    format!("unsupported storage_identifier '{other}' (expected sqlite3 or mcap)"),
                ))
            }
        };
        if !info.compression_format.is_empty()
            || !matches!(info.compression_mode.as_str(), "" | "NONE")
        {
            return Err(Error::format(
                meta_path.display().to_string(),
                format!(
                    "compressed bags ({} {}) are not supported; decompress with `ros2 bag convert` first",
                    info.compression_mode, info.compression_format
                ),
            ));
        }
        if info.relative_file_paths.is_empty() {
            return Err(Error::format(
                meta_path.display().to_string(),
                "relative_file_paths is empty: the bag lists no storage files",
            ));
        }
        let mut warnings = Vec::new();
        if info.version > NEWEST_METADATA_VERSION {
            warnings.push(format!(
                "{}: metadata version {} is newer than this reader knows (1–{NEWEST_METADATA_VERSION}); \
                 read as version {NEWEST_METADATA_VERSION}",
                meta_path.display(),
                info.version
            ));
        }
        let topics = info
            .topics_with_message_count
            .into_iter()
            .map(|t| TopicInfo {
                name: t.topic_metadata.name,
                type_name: t.topic_metadata.type_name,
                serialization_format: t.topic_metadata.serialization_format,
                message_count: t.message_count,
            })
            .collect();
        let files = info
            .relative_file_paths
            .iter()
            .map(|p| dir.join(p))
            .collect();
        Ok(Self {
            dir,
            version: info.version,
            storage,
            topics,
            files,
            warnings,
        })
    }

    /// The topic called `name`.
    pub fn topic(&self, name: &str) -> Option<&TopicInfo> {
        self.topics.iter().find(|t| t.name == name)
    }
}

/// One serialized message from storage.
#[derive(Debug, Clone, PartialEq)]
pub struct RawMessage {
    /// Index into the topic list the reader was opened with.
    pub topic: usize,
    /// Receive time (rosbag2 `timestamp` / MCAP `log_time`), nanoseconds since the epoch.
    pub log_time_ns: i64,
    /// The CDR bytes, encapsulation header included.
    pub data: Vec<u8>,
}

/// Streams the messages of chosen topics from all storage files of a bag, file by file.
pub struct MessageReader {
    files: VecDeque<PathBuf>,
    topics: Vec<String>,
    /// What `metadata.yaml` says of each topic, checked against each storage file.
    expected: Vec<Option<TopicInfo>>,
    storage: StorageKind,
    current: Option<FileReader>,
    failed: bool,
}

// One per bag being read, so the size difference of the variants costs nothing worth a box.
#[allow(clippy::large_enum_variant)]
enum FileReader {
    Sqlite(SqliteReader),
    Mcap(McapReader),
}

impl MessageReader {
    /// A reader of `topics` (names) of the bag described by `meta`.
    pub fn new(meta: &BagMetadata, topics: &[&str]) -> Self {
        Self {
            files: meta.files.iter().cloned().collect(),
            topics: topics.iter().map(|s| s.to_string()).collect(),
            expected: topics.iter().map(|t| meta.topic(t).cloned()).collect(),
            storage: meta.storage,
            current: None,
            failed: false,
        }
    }

    /// The storage file currently being read.
    pub fn current_file(&self) -> Option<&Path> {
        match &self.current {
            Some(FileReader::Sqlite(r)) => Some(&r.path),
            Some(FileReader::Mcap(r)) => Some(&r.path),
            None => None,
        }
    }

    fn next_inner(&mut self) -> Option<Result<RawMessage>> {
        loop {
            if self.current.is_none() {
                let path = self.files.pop_front()?;
                let reader = match self.storage {
                    StorageKind::Sqlite => SqliteReader::open(&path, &self.topics, &self.expected)
                        .map(FileReader::Sqlite),
                    StorageKind::Mcap => {
                        McapReader::open(&path, &self.topics, &self.expected).map(FileReader::Mcap)
                    }
                };
                match reader {
                    Ok(r) => self.current = Some(r),
                    Err(e) => return Some(Err(e)),
                }
            }
            let item = match self.current.as_mut() {
                Some(FileReader::Sqlite(r)) => r.next(),
                Some(FileReader::Mcap(r)) => r.next(),
                None => None,
            };
            match item {
                Some(x) => return Some(x),
                None => self.current = None,
            }
        }
    }
}

impl Iterator for MessageReader {
    type Item = Result<RawMessage>;

    /// After the first error the reader ends: storage errors (a truncated file) are fatal.
    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        let item = self.next_inner();
        if matches!(item, Some(Err(_))) {
            self.failed = true;
        }
        item
    }
}

const SQLITE_PAGE_ROWS: usize = 32;

struct SqliteReader {
    path: PathBuf,
    conn: rusqlite::Connection,
    /// rosbag2 topic id → index into the requested topic list.
    topic_ids: HashMap<i64, usize>,
    id_list: String,
    last: Option<(i64, i64)>,
    page: VecDeque<(i64, RawMessage)>,
    done: bool,
}

/// Refuses a storage file (`path`) whose topic `name` has another message type or serialization
/// format than `metadata.yaml` gives it: which one would the messages be? (A `.db3` with another
/// type was read as the metadata's type before.)
fn check_topic(
    path: &Path,
    name: &str,
    type_name: &str,
    format: &str,
    expected: Option<&TopicInfo>,
) -> Result<()> {
    let Some(want) = expected else {
        return Ok(());
    };
    if !want.type_name.is_empty() && type_name != want.type_name {
        return Err(Error::format(
            path.display().to_string(),
            format!(
                "topic {name} has type {type_name} in the storage file but {} in metadata.yaml",
                want.type_name
            ),
        ));
    }
    if !format.is_empty()
        && !want.serialization_format.is_empty()
        && format != want.serialization_format
    {
        return Err(Error::format(
            path.display().to_string(),
            format!(
                "topic {name} has serialization format '{format}' in the storage file but '{}' \
                 in metadata.yaml",
                want.serialization_format
            ),
        ));
    }
    if !format.is_empty() && format != "cdr" {
        return Err(Error::format(
            path.display().to_string(),
            format!(
                "topic {name}: serialization format '{format}' is not supported (expected cdr)"
            ),
        ));
    }
    Ok(())
}

impl SqliteReader {
    fn open(path: &Path, topics: &[String], expected: &[Option<TopicInfo>]) -> Result<Self> {
        let loc = path.display().to_string();
        let sql_err = |e: rusqlite::Error| {
            Error::format(
                loc.clone(),
                format!(
                    "cannot read the SQLite storage file ({e}); it may be truncated or not a .db3"
                ),
            )
        };
        if !path.is_file() {
            return Err(Error::format(
                loc.clone(),
                "storage file listed in metadata.yaml is missing",
            ));
        }
        let conn = rusqlite::Connection::open_with_flags(
            path,
            rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY | rusqlite::OpenFlags::SQLITE_OPEN_NO_MUTEX,
        )
        .map_err(sql_err)?;
        let mut topic_ids = HashMap::new();
        {
            let mut stmt = conn
                .prepare("SELECT id, name, type, serialization_format FROM topics")
                .map_err(sql_err)?;
            let rows = stmt
                .query_map([], |r| {
                    Ok((
                        r.get::<_, i64>(0)?,
                        r.get::<_, String>(1)?,
                        r.get::<_, String>(2)?,
                        r.get::<_, String>(3)?,
                    ))
                })
                .map_err(sql_err)?;
            for row in rows {
                let (id, name, type_name, format) = row.map_err(sql_err)?;
                if let Some(i) = topics.iter().position(|t| *t == name) {
                    check_topic(
                        path,
                        &name,
                        &type_name,
                        &format,
                        expected.get(i).and_then(Option::as_ref),
                    )?;
                    topic_ids.insert(id, i);
                }
            }
        }
        let id_list = topic_ids
            .keys()
            .map(|k| k.to_string())
            .collect::<Vec<_>>()
            .join(",");
        let done = topic_ids.is_empty();
        Ok(Self {
            path: path.to_path_buf(),
            conn,
            topic_ids,
            id_list,
            last: None,
            page: VecDeque::new(),
            done,
        })
    }

    fn fetch_page(&mut self) -> Result<()> {
        let (after_ts, after_id) = self.last.unwrap_or((i64::MIN, i64::MIN));
        // Topic ids are integers we read from the file, so formatting them into the query is safe.
        let sql = format!(
            "SELECT id, topic_id, timestamp, data FROM messages WHERE topic_id IN ({}) \
             AND (timestamp > ?1 OR (timestamp = ?1 AND id > ?2)) ORDER BY timestamp, id LIMIT {}",
            self.id_list, SQLITE_PAGE_ROWS
        );
        let loc = self.path.display().to_string();
        // Before the first message there is no timestamp to name (the query's i64::MIN is not one).
        let place = match self.last {
            Some((ts, id)) => format!("after message {id} (timestamp {ts} ns)"),
            None => "reading its first messages".to_string(),
        };
        let sql_err = |e: rusqlite::Error| {
            Error::format(
                loc.clone(),
                format!("SQLite storage is corrupt or truncated {place}: {e}"),
            )
        };
        let mut stmt = self.conn.prepare_cached(&sql).map_err(sql_err)?;
        let mut rows = stmt
            .query(rusqlite::params![after_ts, after_id])
            .map_err(sql_err)?;
        let mut n = 0;
        while let Some(row) = rows.next().map_err(sql_err)? {
            let id: i64 = row.get(0).map_err(sql_err)?;
            let topic_id: i64 = row.get(1).map_err(sql_err)?;
            let ts: i64 = row.get(2).map_err(sql_err)?;
            let data: Vec<u8> = row.get(3).map_err(sql_err)?;
            let topic = self.topic_ids.get(&topic_id).copied().unwrap_or(0);
            self.last = Some((ts, id));
            self.page.push_back((
                id,
                RawMessage {
                    topic,
                    log_time_ns: ts,
                    data,
                },
            ));
            n += 1;
        }
        if n < SQLITE_PAGE_ROWS {
            self.done = true;
        }
        Ok(())
    }

    fn next(&mut self) -> Option<Result<RawMessage>> {
        if self.page.is_empty() && !self.done {
            if let Err(e) = self.fetch_page() {
                self.done = true;
                return Some(Err(e));
            }
        }
        self.page.pop_front().map(|(_, m)| Ok(m))
    }
}

struct McapReader {
    path: PathBuf,
    file: BufReader<File>,
    reader: mcap::sans_io::LinearReader,
    /// MCAP channel id → index into the requested topic list (only channels we want).
    channels: HashMap<u16, usize>,
    /// MCAP schema id → schema name (the ROS 2 message type).
    schemas: HashMap<u16, String>,
    topics: Vec<String>,
    expected: Vec<Option<TopicInfo>>,
    /// Bytes handed to the reader so far: the error position for a truncated file.
    bytes_read: u64,
    done: bool,
}

impl McapReader {
    fn open(path: &Path, topics: &[String], expected: &[Option<TopicInfo>]) -> Result<Self> {
        let file = crate::error::open_regular_file(path)?;
        Ok(Self {
            path: path.to_path_buf(),
            file: BufReader::with_capacity(1 << 16, file),
            reader: mcap::sans_io::LinearReader::new(),
            channels: HashMap::new(),
            schemas: HashMap::new(),
            topics: topics.to_vec(),
            expected: expected.to_vec(),
            bytes_read: 0,
            done: false,
        })
    }

    fn err(&self, what: impl std::fmt::Display) -> Error {
        Error::format(
            format!("{}: byte {}", self.path.display(), self.bytes_read),
            format!("MCAP storage is corrupt or truncated: {what}"),
        )
    }

    fn next(&mut self) -> Option<Result<RawMessage>> {
        use mcap::sans_io::LinearReadEvent;
        while !self.done {
            let event = match self.reader.next_event() {
                None => {
                    self.done = true;
                    return None;
                }
                Some(Err(e)) => {
                    self.done = true;
                    return Some(Err(self.err(e)));
                }
                Some(Ok(ev)) => ev,
            };
            match event {
                LinearReadEvent::ReadRequest(n) => {
                    let buf = self.reader.insert(n);
                    match self.file.read(buf) {
                        Ok(read) => {
                            self.bytes_read += read as u64;
                            self.reader.notify_read(read);
                        }
                        Err(e) => {
                            self.done = true;
                            return Some(Err(Error::io(&self.path, e)));
                        }
                    }
                }
                LinearReadEvent::Record { data, opcode } => {
                    let record = match mcap::parse_record(opcode, data) {
                        Ok(r) => r,
                        Err(e) => {
                            self.done = true;
                            let msg = format!("bad record (opcode 0x{opcode:02x}): {e}");
                            return Some(Err(self.err(msg)));
                        }
                    };
                    match record {
                        mcap::records::Record::Schema { header, .. } => {
                            self.schemas.insert(header.id, header.name.clone());
                        }
                        mcap::records::Record::Channel(ch) => {
                            if let Some(i) = self.topics.iter().position(|t| *t == ch.topic) {
                                // A schema id the file has not defined (yet) is not checked.
                                let type_name = self.schemas.get(&ch.schema_id);
                                if let Some(type_name) = type_name {
                                    if let Err(e) = check_topic(
                                        &self.path,
                                        &ch.topic,
                                        type_name,
                                        &ch.message_encoding,
                                        self.expected.get(i).and_then(Option::as_ref),
                                    ) {
                                        self.done = true;
                                        return Some(Err(e));
                                    }
                                }
                                self.channels.insert(ch.id, i);
                            }
                        }
                        mcap::records::Record::Message { header, data } => {
                            if let Some(&topic) = self.channels.get(&header.channel_id) {
                                return Some(Ok(RawMessage {
                                    topic,
                                    log_time_ns: header.log_time as i64,
                                    data: data.into_owned(),
                                }));
                            }
                        }
                        _ => {}
                    }
                }
            }
        }
        None
    }
}

/// Counts the messages per topic actually present in storage (for `lidartrack info`), in the
/// order of `meta.topics`.
pub fn count_messages(meta: &BagMetadata) -> Result<Vec<u64>> {
    let names: Vec<&str> = meta.topics.iter().map(|t| t.name.as_str()).collect();
    let mut counts = vec![0u64; names.len()];
    match meta.storage {
        StorageKind::Sqlite => {
            for path in &meta.files {
                let expected: Vec<Option<TopicInfo>> =
                    meta.topics.iter().cloned().map(Some).collect();
                let r = SqliteReader::open(
                    path,
                    &meta
                        .topics
                        .iter()
                        .map(|t| t.name.clone())
                        .collect::<Vec<_>>(),
                    &expected,
                )?;
                let loc = path.display().to_string();
                let sql_err = |e: rusqlite::Error| {
                    Error::format(
                        loc.clone(),
                        format!("SQLite storage is corrupt or truncated: {e}"),
                    )
                };
                let mut stmt = r
                    .conn
                    .prepare("SELECT topic_id, COUNT(*) FROM messages GROUP BY topic_id")
                    .map_err(sql_err)?;
                let rows = stmt
                    .query_map([], |row| Ok((row.get::<_, i64>(0)?, row.get::<_, i64>(1)?)))
                    .map_err(sql_err)?;
                for row in rows {
                    let (id, n) = row.map_err(sql_err)?;
                    if let Some(&i) = r.topic_ids.get(&id) {
                        counts[i] += n as u64;
                    }
                }
            }
        }
        StorageKind::Mcap => {
            for m in MessageReader::new(meta, &names) {
                counts[m?.topic] += 1;
            }
        }
    }
    Ok(counts)
}

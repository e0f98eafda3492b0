//! Writes rosbag2 folders (`metadata.yaml` + one SQLite `.db3` or MCAP file): topics and
//! serialized CDR messages in, a bag `ros2 bag play` and lidartrack read out.
//!
//! Used to make test bags of unusual layouts; it is also the base for exporting tracks with
//! standard ROS 2 types. MCAP channels carry the type name as `ros2msg` schema; the message
//! definition text is left empty, which rosbag2 accepts (it resolves types by name) but which
//! Foxglove cannot decode without the type installed.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use super::storage::StorageKind;
use crate::error::{Error, Result};

enum Backend {
    Sqlite(rusqlite::Connection),
    Mcap(Box<mcap::Writer<BufWriter<File>>>),
}

struct TopicEntry {
    name: String,
    type_name: String,
    count: u64,
    mcap_channel: u16,
}

/// A rosbag2 folder being written.
pub struct BagWriter {
    dir: PathBuf,
    file_name: String,
    backend: Backend,
    topics: Vec<TopicEntry>,
    start_ns: Option<i64>,
    end_ns: i64,
    total: u64,
    sequence: u32,
}

impl BagWriter {
    /// Creates the folder `dir` (it must not exist yet, like `ros2 bag record -o`).
    pub fn create(dir: impl AsRef<Path>, storage: StorageKind) -> Result<Self> {
        let dir = dir.as_ref().to_path_buf();
        if dir.exists() {
            return Err(Error::invalid(
                dir.display().to_string(),
                "output bag folder already exists",
            ));
        }
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        let stem = dir
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "bag".into());
        let loc = |p: &Path, e: &dyn std::fmt::Display| {
            Error::format(p.display().to_string(), e.to_string())
        };
        let (file_name, backend) = match storage {
            StorageKind::Sqlite => {
                let name = format!("{stem}_0.db3");
                let path = dir.join(&name);
                let conn = rusqlite::Connection::open(&path).map_err(|e| loc(&path, &e))?;
                conn.execute_batch(
                    "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY,ros_distro TEXT NOT NULL);
                     INSERT INTO schema VALUES (3, 'humble');
                     CREATE TABLE metadata(id INTEGER PRIMARY KEY,metadata_version INTEGER NOT NULL,metadata TEXT NOT NULL);
                     CREATE TABLE topics(id INTEGER PRIMARY KEY,name TEXT NOT NULL,type TEXT NOT NULL,serialization_format TEXT NOT NULL,offered_qos_profiles TEXT NOT NULL);
                     CREATE TABLE messages(id INTEGER PRIMARY KEY,topic_id INTEGER NOT NULL,timestamp INTEGER NOT NULL, data BLOB NOT NULL);
                     CREATE INDEX timestamp_idx ON messages (timestamp ASC);
                     BEGIN;",
                )
                .map_err(|e| loc(&path, &e))?;
                (name, Backend::Sqlite(conn))
            }
            StorageKind::Mcap => {
                let name = format!("{stem}_0.mcap");
                let path = dir.join(&name);
                let f = File::create(&path).map_err(|e| Error::io(&path, e))?;
                let w = mcap::WriteOptions::new()
                    .profile("ros2")
                    .create(BufWriter::new(f))
                    .map_err(|e| loc(&path, &e))?;
                (name, Backend::Mcap(Box::new(w)))
            }
        };
        Ok(Self {
            dir,
            file_name,
            backend,
            topics: Vec::new(),
            start_ns: None,
            end_ns: 0,
            total: 0,
            sequence: 0,
        })
    }

    fn err(&self, e: impl std::fmt::Display) -> Error {
        Error::format(
            self.dir.join(&self.file_name).display().to_string(),
            e.to_string(),
        )
    }

    /// Adds a topic of ROS 2 type `type_name` (for example `sensor_msgs/msg/PointCloud2`);
    /// returns its handle for [`BagWriter::write`].
    pub fn add_topic(&mut self, name: &str, type_name: &str) -> Result<usize> {
        let id = self.topics.len();
        let mut mcap_channel = 0;
        match &mut self.backend {
            Backend::Sqlite(conn) => {
                conn.execute(
                    "INSERT INTO topics (id, name, type, serialization_format, offered_qos_profiles) VALUES (?1, ?2, ?3, 'cdr', '')",
                    rusqlite::params![id as i64 + 1, name, type_name],
                )
                .map_err(|e| Error::format(self.dir.display().to_string(), e.to_string()))?;
            }
            Backend::Mcap(w) => {
                let res = w
                    .add_schema(type_name, "ros2msg", b"")
                    .and_then(|schema| w.add_channel(schema, name, "cdr", &BTreeMap::new()));
                mcap_channel =
                    res.map_err(|e| Error::format(self.dir.display().to_string(), e.to_string()))?;
            }
        }
        self.topics.push(TopicEntry {
            name: name.into(),
            type_name: type_name.into(),
            count: 0,
            mcap_channel,
        });
        Ok(id)
    }

    /// Writes one serialized message (CDR with encapsulation header) received at `log_time_ns`.
    pub fn write(&mut self, topic: usize, log_time_ns: i64, data: &[u8]) -> Result<()> {
        let Some(entry) = self.topics.get(topic) else {
            return Err(Error::invalid(
                "bag writer",
                format!("unknown topic handle {topic}"),
            ));
        };
        let channel = entry.mcap_channel;
        let res = match &mut self.backend {
            Backend::Sqlite(conn) => conn
                .execute(
                    "INSERT INTO messages (topic_id, timestamp, data) VALUES (?1, ?2, ?3)",
                    rusqlite::params![topic as i64 + 1, log_time_ns, data],
                )
                .map(|_| ())
                .map_err(|e| e.to_string()),
            Backend::Mcap(w) => w
                .write_to_known_channel(
                    &mcap::records::MessageHeader {
                        channel_id: channel,
                        sequence: self.sequence,
                        log_time: log_time_ns.max(0) as u64,
                        publish_time: log_time_ns.max(0) as u64,
                    },
                    data,
                )
                .map_err(|e| e.to_string()),
        };
        res.map_err(|e| self.err(e))?;
        self.sequence = self.sequence.wrapping_add(1);
        self.topics[topic].count += 1;
        self.total += 1;
        self.start_ns = Some(self.start_ns.map_or(log_time_ns, |s| s.min(log_time_ns)));
        self.end_ns = self.end_ns.max(log_time_ns);
        Ok(())
    }

    /// Closes the storage file and writes `metadata.yaml`.
    pub fn finish(mut self) -> Result<PathBuf> {
        match &mut self.backend {
            Backend::Sqlite(conn) => conn.execute_batch("COMMIT;").map_err(|e| self.err(e))?,
            Backend::Mcap(w) => {
                w.finish().map_err(|e| self.err(e))?;
            }
        }
        let start = self.start_ns.unwrap_or(0);
        let duration = self.end_ns.max(start) - start;
        let storage = match self.backend {
            Backend::Sqlite(_) => "sqlite3",
            Backend::Mcap(_) => "mcap",
        };
        let mut y = String::new();
        y.push_str("rosbag2_bagfile_information:\n  version: 5\n");
        y.push_str(&format!("  storage_identifier: {storage}\n"));
        y.push_str(&format!("  duration:\n    nanoseconds: {duration}\n"));
        y.push_str(&format!(
            "  starting_time:\n    nanoseconds_since_epoch: {start}\n"
        ));
        y.push_str(&format!(
            "  message_count: {}\n  topics_with_message_count:\n",
            self.total
        ));
        for t in &self.topics {
            y.push_str(&format!(
                "    - topic_metadata:\n        name: {}\n        type: {}\n        serialization_format: cdr\n        offered_qos_profiles: \"\"\n      message_count: {}\n",
                t.name, t.type_name, t.count
            ));
        }
        y.push_str("  compression_format: \"\"\n  compression_mode: \"\"\n");
        y.push_str(&format!(
            "  relative_file_paths:\n    - {}\n",
            self.file_name
        ));
        y.push_str(&format!(
            "  files:\n    - path: {}\n      starting_time:\n        nanoseconds_since_epoch: {start}\n      duration:\n        nanoseconds: {duration}\n      message_count: {}\n",
            self.file_name, self.total
        ));
        let meta = self.dir.join("metadata.yaml");
        std::fs::write(&meta, y).map_err(|e| Error::io(&meta, e))?;
        Ok(self.dir.clone())
    }
}

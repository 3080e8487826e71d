//! A reader of the highD dataset's recording format (three CSV files per
//! recording `NN`: `NN_recordingMeta.csv`, `NN_tracksMeta.csv`,
//! `NN_tracks.csv`, each a header row naming its columns, then one row per
//! recording, vehicle or vehicle-frame).
//!
//! Columns are found by name, so extra columns and any column order are
//! accepted; the ones read are `frameRate` (recordingMeta); `id`, `width`
//! (the vehicle's length along x), `class` and `drivingDirection`
//! (tracksMeta); `frame, id, x, y, xVelocity, xAcceleration, precedingId,
//! dhw, thw, laneId` (tracks). Every bad value is a [`HighDError`] naming the
//! file, the line, the column and the form expected. Files above
//! [`MAX_FILE_BYTES`] are refused before they are read, which bounds the rows
//! and so the memory an import can take.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The largest CSV file read (highD's largest `tracks.csv` is about a fifth of it).
pub const MAX_FILE_BYTES: u64 = 512 << 20;

/// A malformed highD file, located.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HighDError {
    /// The file could not be read, or is not UTF-8.
    #[error("{file}: cannot read it: {why}")]
    Io {
        /// The file's path.
        file: String,
        /// The I/O error, or why the text is not UTF-8.
        why: String,
    },
    /// The file is larger than [`MAX_FILE_BYTES`].
    #[error("{file}: {size} bytes, above the limit of {limit} bytes")]
    TooLarge {
        /// The file's path.
        file: String,
        /// Its size, in bytes.
        size: u64,
        /// The largest size read, in bytes.
        limit: u64,
    },
    /// The file has no header row.
    #[error("{file}: no header row; expected a first line naming the columns, e.g. `{expected}`")]
    Empty {
        /// The file's path.
        file: String,
        /// The columns the reader needs, comma-separated.
        expected: String,
    },
    /// The header lacks a column the reader needs.
    #[error("{file}, line 1: the header has no column `{column}`; expected highD's header, which names {expected}")]
    MissingColumn {
        /// The file's path.
        file: String,
        /// The missing column.
        column: String,
        /// All the columns the reader needs.
        expected: String,
    },
    /// A row has a different number of fields than the header.
    #[error("{file}, line {line}: {found} fields, expected {expected} (one per header column)")]
    FieldCount {
        /// The file's path.
        file: String,
        /// 1-based line number.
        line: usize,
        /// Fields on the line.
        found: usize,
        /// Columns in the header.
        expected: usize,
    },
    /// A field does not parse as the form its column needs.
    #[error("{file}, line {line}, column `{column}`: `{found}` is not {expected}")]
    BadValue {
        /// The file's path.
        file: String,
        /// 1-based line number.
        line: usize,
        /// The column.
        column: String,
        /// The field as written.
        found: String,
        /// The form expected, with an example.
        expected: String,
    },
    /// A field parses but is inconsistent with the rest of the data.
    #[error("{file}, line {line}, column `{column}`: {why}; expected {expected}")]
    Invalid {
        /// The file's path.
        file: String,
        /// 1-based line number.
        line: usize,
        /// The column.
        column: String,
        /// What is inconsistent.
        why: String,
        /// What the data should satisfy.
        expected: String,
    },
}

/// A vehicle's class as highD names it.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct VehicleClass(pub String);

/// One frame of one vehicle (`tracks.csv`), in highD's image coordinates:
/// x, y the upper-left corner of the bounding box, velocities signed along x.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackRow {
    /// Frame number within the recording.
    pub frame: u32,
    /// x of the bounding box's upper-left corner, in metres.
    pub x: f64,
    /// y of the bounding box's upper-left corner, in metres.
    pub y: f64,
    /// Velocity along x, in m/s (negative towards −x).
    pub x_velocity: f64,
    /// Acceleration along x, in m/s².
    pub x_acceleration: f64,
    /// The vehicle ahead in the same lane, 0 for none.
    pub preceding_id: u32,
    /// Distance headway to the vehicle ahead, in metres (highD's `dhw`, 0 for none).
    pub dhw: f64,
    /// Time headway to the vehicle ahead, in seconds (highD's `thw`, 0 for none).
    pub thw: f64,
    /// highD's lane number.
    pub lane_id: u32,
}

/// One vehicle: its static data (`tracksMeta.csv`) and its frames in order.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// Vehicle id, at least 1.
    pub id: u32,
    /// The bounding box's extent along x (highD's `width`): the vehicle's length.
    pub length: f64,
    /// highD's `class`, e.g. `Car` or `Truck`.
    pub class: VehicleClass,
    /// 1: upper lanes, driving towards −x; 2: lower lanes, towards +x.
    pub driving_direction: u8,
    /// Consecutive frames, ascending.
    pub rows: Vec<TrackRow>,
}

impl Track {
    /// The row of `frame`, if the vehicle is visible then.
    pub fn at(&self, frame: u32) -> Option<&TrackRow> {
        let first = self.rows.first()?.frame;
        self.rows.get(frame.checked_sub(first)? as usize)
    }
    /// +1 for a vehicle driving towards +x, −1 towards −x.
    pub fn sign(&self) -> f64 {
        if self.driving_direction == 1 {
            -1.0
        } else {
            1.0
        }
    }
    /// Position of the front bumper along the driving direction at `r`.
    pub fn front(&self, r: &TrackRow) -> f64 {
        // The box's upper-left corner is its rear towards +x, its front towards −x.
        if self.driving_direction == 1 {
            -r.x
        } else {
            r.x + self.length
        }
    }
    /// Position of the rear bumper along the driving direction at `r`.
    pub fn rear(&self, r: &TrackRow) -> f64 {
        self.front(r) - self.length
    }
}

/// One recording: its frame rate and vehicles, by id.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// The recording's name, e.g. `01`.
    pub name: String,
    /// Frames per second, in (0, 1000].
    pub frame_rate: f64,
    /// Its vehicles by id.
    pub tracks: BTreeMap<u32, Track>,
}

/// The three files of recording `name` (e.g. `01`) in `dir`.
pub fn files(dir: &Path, name: &str) -> [PathBuf; 3] {
    [
        dir.join(format!("{name}_recordingMeta.csv")),
        dir.join(format!("{name}_tracksMeta.csv")),
        dir.join(format!("{name}_tracks.csv")),
    ]
}

/// Reads recording `name` from `dir`.
pub fn read(dir: &Path, name: &str) -> Result<Recording, HighDError> {
    let [rec, meta, tracks] = files(dir, name);
    let texts = [read_text(&rec)?, read_text(&meta)?, read_text(&tracks)?];
    parse(
        name,
        [
            (&rec.display().to_string(), &texts[0]),
            (&meta.display().to_string(), &texts[1]),
            (&tracks.display().to_string(), &texts[2]),
        ],
    )
}

/// Reads a file of at most [`MAX_FILE_BYTES`].
pub fn read_text(path: &Path) -> Result<String, HighDError> {
    let file = path.display().to_string();
    let io = |e: std::io::Error| HighDError::Io {
        file: file.clone(),
        why: e.to_string(),
    };
    let size = std::fs::metadata(path).map_err(io)?.len();
    if size > MAX_FILE_BYTES {
        return Err(HighDError::TooLarge {
            file,
            size,
            limit: MAX_FILE_BYTES,
        });
    }
    let bytes = std::fs::read(path).map_err(io)?;
    String::from_utf8(bytes).map_err(|e| HighDError::Io {
        file: file.clone(),
        why: format!("not UTF-8 text ({e})"),
    })
}

/// Parses the texts of (recordingMeta, tracksMeta, tracks), each with its file name.
pub fn parse(name: &str, texts: [(&str, &str); 3]) -> Result<Recording, HighDError> {
    let frame_rate = parse_recording_meta(texts[0].0, texts[0].1)?;
    let mut tracks = parse_tracks_meta(texts[1].0, texts[1].1)?;
    parse_tracks(texts[2].0, texts[2].1, &mut tracks)?;
    Ok(Recording {
        name: name.to_string(),
        frame_rate,
        tracks,
    })
}

/// A CSV text with its header's column positions.
struct Table<'a> {
    file: &'a str,
    columns: Vec<&'a str>,
    lines: std::iter::Skip<std::iter::Enumerate<std::str::Lines<'a>>>,
}

impl<'a> Table<'a> {
    fn new(file: &'a str, text: &'a str, required: &[&str]) -> Result<Self, HighDError> {
        let header = text.lines().next().map(str::trim).unwrap_or("");
        if header.is_empty() {
            return Err(HighDError::Empty {
                file: file.into(),
                expected: required.join(","),
            });
        }
        let columns: Vec<&str> = header.split(',').map(str::trim).collect();
        for c in required {
            if !columns.contains(c) {
                return Err(HighDError::MissingColumn {
                    file: file.into(),
                    column: c.to_string(),
                    expected: required.join(", "),
                });
            }
        }
        Ok(Table {
            file,
            columns,
            lines: text.lines().enumerate().skip(1),
        })
    }

    /// The next non-blank row as (line number, fields).
    fn next_row(&mut self) -> Result<Option<Row<'a>>, HighDError> {
        for (i, line) in self.lines.by_ref() {
            let line = line.trim_end_matches('\r');
            if line.trim().is_empty() {
                continue;
            }
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            if fields.len() != self.columns.len() {
                return Err(HighDError::FieldCount {
                    file: self.file.into(),
                    line: i + 1,
                    found: fields.len(),
                    expected: self.columns.len(),
                });
            }
            return Ok(Some(Row {
                file: self.file,
                line: i + 1,
                columns: self.columns.clone(),
                fields,
            }));
        }
        Ok(None)
    }
}

/// One row: its line and its fields by column name.
struct Row<'a> {
    file: &'a str,
    line: usize,
    columns: Vec<&'a str>,
    fields: Vec<&'a str>,
}

impl Row<'_> {
    fn raw(&self, column: &str) -> &str {
        self.columns
            .iter()
            .position(|c| *c == column)
            .map_or("", |i| self.fields[i])
    }
    fn bad(&self, column: &str, expected: &str) -> HighDError {
        HighDError::BadValue {
            file: self.file.into(),
            line: self.line,
            column: column.into(),
            found: self.raw(column).into(),
            expected: expected.into(),
        }
    }
    fn invalid(&self, column: &str, why: String, expected: &str) -> HighDError {
        HighDError::Invalid {
            file: self.file.into(),
            line: self.line,
            column: column.into(),
            why,
            expected: expected.into(),
        }
    }
    /// A finite number.
    fn num(&self, column: &str) -> Result<f64, HighDError> {
        self.raw(column)
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| self.bad(column, "a finite number, e.g. 24.92"))
    }
    /// A finite number ≥ 0.
    fn non_negative(&self, column: &str) -> Result<f64, HighDError> {
        self.num(column)
            .ok()
            .filter(|v| *v >= 0.0)
            .ok_or_else(|| self.bad(column, "a finite number ≥ 0, e.g. 35.4"))
    }
    /// A non-negative integer.
    fn int(&self, column: &str) -> Result<u32, HighDError> {
        self.raw(column)
            .parse::<u32>()
            .map_err(|_| self.bad(column, "a non-negative integer, e.g. 12"))
    }
}

fn parse_recording_meta(file: &str, text: &str) -> Result<f64, HighDError> {
    let mut t = Table::new(file, text, &["id", "frameRate"])?;
    let row = t.next_row()?.ok_or_else(|| HighDError::Invalid {
        file: file.into(),
        line: 2,
        column: "frameRate".into(),
        why: "the file has no data row".into(),
        expected: "one row describing the recording".into(),
    })?;
    let rate = row.num("frameRate")?;
    if !(rate > 0.0 && rate <= 1000.0) {
        return Err(row.bad("frameRate", "frames per second in (0, 1000], e.g. 25"));
    }
    Ok(rate)
}

fn parse_tracks_meta(file: &str, text: &str) -> Result<BTreeMap<u32, Track>, HighDError> {
    let mut t = Table::new(file, text, &["id", "width", "class", "drivingDirection"])?;
    let mut tracks = BTreeMap::new();
    while let Some(row) = t.next_row()? {
        let id = row.int("id")?;
        if id == 0 {
            return Err(row.bad("id", "a vehicle id ≥ 1 (0 means \"no vehicle\")"));
        }
        let length = row.num("width")?;
        if !(length > 0.0 && length < 100.0) {
            return Err(row.bad("width", "the vehicle's length in metres, in (0, 100)"));
        }
        let class = row.raw("class");
        if class.is_empty() || !class.chars().all(|c| c.is_ascii_alphanumeric()) {
            return Err(row.bad("class", "a class name such as Car or Truck"));
        }
        let driving_direction = match row.raw("drivingDirection") {
            "1" => 1,
            "2" => 2,
            _ => return Err(row.bad("drivingDirection", "1 (towards −x) or 2 (towards +x)")),
        };
        let track = Track {
            id,
            length,
            class: VehicleClass(class.to_string()),
            driving_direction,
            rows: Vec::new(),
        };
        if tracks.insert(id, track).is_some() {
            return Err(row.invalid(
                "id",
                format!("vehicle {id} appears twice"),
                "one row per vehicle",
            ));
        }
    }
    Ok(tracks)
}

const TRACK_COLUMNS: &[&str] = &[
    "frame",
    "id",
    "x",
    "y",
    "xVelocity",
    "xAcceleration",
    "precedingId",
    "dhw",
    "thw",
    "laneId",
];

fn parse_tracks(
    file: &str,
    text: &str,
    tracks: &mut BTreeMap<u32, Track>,
) -> Result<(), HighDError> {
    let mut t = Table::new(file, text, TRACK_COLUMNS)?;
    // Preceding ids are checked once every vehicle's rows are in.
    let mut preceding: Vec<(usize, u32)> = Vec::new();
    while let Some(row) = t.next_row()? {
        let id = row.int("id")?;
        let r = TrackRow {
            frame: row.int("frame")?,
            x: row.num("x")?,
            y: row.num("y")?,
            x_velocity: row.num("xVelocity")?,
            x_acceleration: row.num("xAcceleration")?,
            preceding_id: row.int("precedingId")?,
            dhw: row.non_negative("dhw")?,
            thw: row.non_negative("thw")?,
            lane_id: row.int("laneId")?,
        };
        let Some(track) = tracks.get_mut(&id) else {
            return Err(row.invalid(
                "id",
                format!("vehicle {id} is not in the recording's tracksMeta"),
                "the id of a vehicle listed in tracksMeta",
            ));
        };
        if let Some(last) = track.rows.last() {
            if r.frame != last.frame.saturating_add(1) {
                return Err(row.invalid(
                    "frame",
                    format!(
                        "vehicle {id}'s frame {} follows its frame {}",
                        r.frame, last.frame
                    ),
                    "each vehicle's frames consecutive and ascending",
                ));
            }
        }
        if r.preceding_id == id {
            return Err(row.invalid(
                "precedingId",
                format!("vehicle {id} precedes itself"),
                "another vehicle's id, or 0",
            ));
        }
        if r.preceding_id != 0 {
            preceding.push((row.line, r.preceding_id));
        }
        track.rows.push(r);
    }
    for (line, p) in preceding {
        if !tracks.contains_key(&p) {
            return Err(HighDError::Invalid {
                file: file.into(),
                line,
                column: "precedingId".into(),
                why: format!("vehicle {p} is not in the recording's tracksMeta"),
                expected: "the id of a vehicle listed in tracksMeta, or 0".into(),
            });
        }
    }
    Ok(())
}

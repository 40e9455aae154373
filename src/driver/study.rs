//! Studies run and written: the records file that an interrupted run resumes from and that
//! shards are merged from, the result as JSON and Markdown, and the figures.
//!
//! The records file (`<study>.records.jsonl`, or `<study>.shard-k-of-n.records.jsonl`) starts
//! with a header line naming the study, a fingerprint of the flowsheet and study as checked,
//! and the shard; then one record per line, appended as chunks finish. A run that finds a
//! records file with the same fingerprint reuses the chunks it holds. At the end the file is
//! rewritten in sample order, so that it is deterministic.

use crate::error::{codes, Error};
use crate::flowsheet::FlowError;
use crate::ir::{Model, Study};
use crate::study::{self, Record, Runner, Shard, StudyResult};
use serde_json::json;
use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Mutex;

fn error(study: &Study, message: String) -> Box<Error> {
    Box::new(Error::new(codes::FLOWSHEET, message, study.span).label("this study"))
}

fn flow_error(study: &Study, e: FlowError) -> Box<Error> {
    let mut err = Error::new(
        codes::FLOWSHEET,
        format!("study `{}`: {}", study.name, e.message),
        e.span.unwrap_or(study.span),
    )
    .label(e.label.unwrap_or_else(|| "this study".into()));
    for n in e.notes {
        err = err.note(n);
    }
    Box::new(err)
}

/// FNV-1a of the whole checked model (units, parameters and components included), the study
/// and the version of aro: records computed for anything else are not reused.
pub fn fingerprint(m: &Model, st: &Study) -> String {
    let text = format!(
        "{}\n{}\n{}",
        env!("CARGO_PKG_VERSION"),
        serde_json::to_string(m).unwrap_or_default(),
        serde_json::to_string(st).unwrap_or_default(),
    );
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The name of a study's records file.
pub fn records_name(st: &Study, shard: Shard) -> String {
    if shard.n == 1 {
        format!("{}.records.jsonl", st.name)
    } else {
        format!(
            "{}.shard-{}-of-{}.records.jsonl",
            st.name,
            shard.k + 1,
            shard.n
        )
    }
}

fn header(m: &Model, st: &Study, shard: Shard) -> String {
    json!({
        "aro_study": st.name,
        "fingerprint": fingerprint(m, st),
        "shard": [shard.k + 1, shard.n],
    })
    .to_string()
}

/// Why a records file cannot be read back.
#[derive(Clone, Debug, PartialEq)]
pub enum RecordsError {
    /// The first line is not a header.
    NoHeader,
    /// The header lacks this field (`study`, `fingerprint`, `shard`).
    Missing(&'static str),
    /// The header's shard is not k of n with 1 <= k <= n.
    BadShard { k: usize, n: usize },
    /// A line (counted from 1) that is not a record, with the parser's message.
    BadLine { line: usize, reason: String },
}

impl std::fmt::Display for RecordsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RecordsError::NoHeader => {
                f.write_str("not a records file: the first line is not its header")
            }
            RecordsError::Missing(what) => write!(f, "no {what} in the header"),
            RecordsError::BadShard { k, n } => write!(f, "shard {k} of {n} in the header"),
            RecordsError::BadLine { line, reason } => write!(f, "line {line}: {reason}"),
        }
    }
}

/// A file a study could not write.
#[derive(Debug)]
pub enum WriteError {
    CreateDir {
        dir: PathBuf,
        error: std::io::Error,
    },
    Write {
        path: PathBuf,
        error: std::io::Error,
    },
}

impl std::fmt::Display for WriteError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            WriteError::CreateDir { dir, error } => {
                write!(f, "cannot create {}: {error}", dir.display())
            }
            WriteError::Write { path, error } => {
                write!(f, "cannot write {}: {error}", path.display())
            }
        }
    }
}

/// A records file's header (study, fingerprint, shard) and records.
pub fn parse_records(text: &str) -> Result<(String, String, Shard, Vec<Record>), RecordsError> {
    let mut lines = text.lines();
    let head: serde_json::Value = lines
        .next()
        .and_then(|l| serde_json::from_str(l).ok())
        .ok_or(RecordsError::NoHeader)?;
    let name = head["aro_study"]
        .as_str()
        .ok_or(RecordsError::Missing("study"))?;
    let fp = head["fingerprint"]
        .as_str()
        .ok_or(RecordsError::Missing("fingerprint"))?;
    let k = head["shard"][0]
        .as_u64()
        .ok_or(RecordsError::Missing("shard"))? as usize;
    let n = head["shard"][1]
        .as_u64()
        .ok_or(RecordsError::Missing("shard"))? as usize;
    if k == 0 || k > n {
        return Err(RecordsError::BadShard { k, n });
    }
    let mut recs = Vec::new();
    for (i, l) in lines.enumerate() {
        if l.trim().is_empty() {
            continue;
        }
        // A line cut short by an interruption is the last one: it is dropped.
        match serde_json::from_str::<Record>(l) {
            Ok(r) => recs.push(r),
            Err(e) if i + 2 == text.lines().count() => {
                let _ = e;
            }
            Err(e) => {
                return Err(RecordsError::BadLine {
                    line: i + 2,
                    reason: e.to_string(),
                })
            }
        }
    }
    Ok((
        name.to_string(),
        fp.to_string(),
        Shard { k: k - 1, n },
        recs,
    ))
}

/// The records file, sorted.
pub fn records_text(m: &Model, st: &Study, shard: Shard, records: &[Record]) -> String {
    let mut s = header(m, st, shard);
    s.push('\n');
    let mut sorted: Vec<&Record> = records.iter().collect();
    sorted.sort_by_key(|r| (r.point, r.sample));
    for r in sorted {
        s.push_str(&serde_json::to_string(r).unwrap_or_default());
        s.push('\n');
    }
    s
}

/// How a study is run.
pub struct RunOptions {
    pub shard: Shard,
    /// The records file to resume from and append to; `None` keeps records in memory.
    pub records: Option<PathBuf>,
    /// Show a progress bar on a terminal when the study takes longer than a second.
    pub progress: bool,
    /// Raised (by a signal) to stop the study: the solves under way finish, the chunks
    /// finished are kept in the records file, and the run ends with [`interrupted`].
    pub stop: Option<&'static AtomicBool>,
}

/// Whether a study's error is its interruption (by [`RunOptions::stop`]).
pub fn interrupted(e: &Error) -> bool {
    e.code == codes::INTERRUPTED
}

/// Runs a study: converges its base point, reuses what the records file holds, and appends
/// records to it as chunks finish.
pub fn run_study(m: &Model, st: &Study, o: &RunOptions) -> Result<StudyResult, Box<Error>> {
    let mut runner = Runner::new(m, st).map_err(|e| flow_error(st, e))?;
    runner.stop = o.stop;
    if o.shard.n > 1 && runner.method().optimises() {
        return Err(error(
            st,
            format!(
                "study `{}` searches, one step after another: only sweeps and Monte-Carlo studies are sharded",
                st.name
            ),
        ));
    }
    let fp = fingerprint(m, st);
    let mut known = BTreeMap::new();
    if let Some(path) = &o.records {
        let existing = read_records(path)
            .map_err(|e| error(st, format!("cannot read {}: {e}", path.display())))?;
        if let Some(text) = existing {
            if let Ok((name, f, sh, recs)) = parse_records(&text) {
                if name == st.name && f == fp && sh == o.shard {
                    // A search numbers its points as it goes.
                    let n_points = if runner.method().optimises() {
                        usize::MAX
                    } else {
                        runner.sweep_points().len()
                    };
                    for r in recs.into_iter().filter(|r| runner.fits(r, n_points)) {
                        known.insert((r.point, r.sample), r);
                    }
                }
            }
        }
    }
    let file = match &o.records {
        Some(path) => {
            let io = |e: std::io::Error| error(st, format!("cannot write {}: {e}", path.display()));
            if let Some(dir) = path.parent() {
                std::fs::create_dir_all(dir).map_err(io)?;
            }
            // Start the file again with what is kept (a new file renamed over the old one, so
            // that an interruption leaves one or the other whole).
            let kept: Vec<Record> = known.values().cloned().collect();
            replace_file(path, &records_text(m, st, o.shard, &kept)).map_err(io)?;
            let f = std::fs::OpenOptions::new()
                .append(true)
                .open(path)
                .map_err(io)?;
            Some(Mutex::new(f))
        }
        None => None,
    };
    let searching = runner.method().optimises();
    let total = if searching {
        0
    } else {
        let pts = runner.sweep_points().len();
        pts * runner.runs().max(1) / o.shard.n
    };
    let bar = indicatif::ProgressBar::hidden();
    bar.set_length(total as u64);
    let template = if searching {
        // A search does not know how many solves it needs.
        "{msg} {spinner} {pos} solves, {elapsed}"
    } else {
        "{msg} [{bar:30}] {pos}/{len} solves, {eta} left"
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(template)
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_message(format!("study {}", st.name));
    let started = std::time::Instant::now();
    let shown = std::sync::atomic::AtomicBool::new(false);
    let write_failed: Mutex<Option<std::io::Error>> = Mutex::new(None);
    let done = |recs: &[Record]| {
        if let Some(f) = &file {
            let mut text = String::new();
            for r in recs {
                text.push_str(&serde_json::to_string(r).unwrap_or_default());
                text.push('\n');
            }
            let mut g = f.lock().unwrap_or_else(|e| e.into_inner());
            if let Err(e) = g.write_all(text.as_bytes()).and_then(|_| g.flush()) {
                let mut first = write_failed.lock().unwrap_or_else(|e| e.into_inner());
                first.get_or_insert(e);
            }
        }
        if o.progress {
            bar.inc(recs.len() as u64);
            if started.elapsed().as_secs_f64() > 1.0
                && !shown.swap(true, std::sync::atomic::Ordering::Relaxed)
            {
                bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
            }
        }
    };
    let result = study::run(&runner, o.shard, &known, &done);
    bar.finish_and_clear();
    if let Some(e) = write_failed.into_inner().unwrap_or_else(|e| e.into_inner()) {
        let path = o
            .records
            .as_deref()
            .unwrap_or(Path::new("the records file"));
        return Err(error(
            st,
            format!("cannot append to {}: {e}", path.display()),
        ));
    }
    if let Some(path) = &o.records {
        replace_file(path, &records_text(m, st, o.shard, &result.records))
            .map_err(|e| error(st, format!("cannot write {}: {e}", path.display())))?;
    }
    if runner.cut_short() {
        return Err(stopped(st, o, &result, total, searching));
    }
    Ok(result)
}

/// The error of a study stopped before its end: what is kept and how to go on.
fn stopped(
    st: &Study,
    o: &RunOptions,
    r: &StudyResult,
    total: usize,
    searching: bool,
) -> Box<Error> {
    let kept = match &o.records {
        Some(p) if searching => format!(
            "the {} solves made are kept in {}: the same command resumes from them",
            r.records.len(),
            p.display()
        ),
        Some(p) => format!(
            "{} of its {total} solves are kept in {}: the same command resumes from them",
            r.records.len(),
            p.display()
        ),
        None => "nothing is kept (no records file)".to_string(),
    };
    Box::new(
        Error::new(
            codes::INTERRUPTED,
            format!("study `{}` was interrupted", st.name),
            st.span,
        )
        .label("this study")
        .note(kept),
    )
}

/// The largest records file read (a records line is about a kilobyte: this is millions of
/// solves).
pub const RECORDS_LIMIT: u64 = 1 << 32;

/// The text of a records file, `None` when there is none; an error when the path is not a
/// regular file (a device, a directory or a pipe is never a records file) or larger than
/// [`RECORDS_LIMIT`].
pub fn read_records(path: &Path) -> std::io::Result<Option<String>> {
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e),
    };
    if !meta.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file",
        ));
    }
    if meta.len() > RECORDS_LIMIT {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "{} bytes, more than a records file holds ({RECORDS_LIMIT})",
                meta.len()
            ),
        ));
    }
    let mut text = String::new();
    std::fs::File::open(path)?
        .take(RECORDS_LIMIT)
        .read_to_string(&mut text)?;
    Ok(Some(text))
}

/// Replaces the file at `path` by `text` through a new file in the same directory, synced and
/// renamed over it: an interruption leaves the old file or the new one, whole, never a part.
pub fn replace_file(path: &Path, text: &str) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let written = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(text.as_bytes())?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written?;
    // The rename itself, made durable where the platform allows (best effort).
    if let Ok(d) = std::fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Combines the records files of every shard of a study into the study's result.
pub fn merge(
    m: &Model,
    st: &Study,
    texts: &[(PathBuf, String)],
) -> Result<StudyResult, Box<Error>> {
    let fp = fingerprint(m, st);
    let mut n_shards = None;
    let mut seen = BTreeMap::new();
    let mut records = Vec::new();
    for (path, text) in texts {
        let (name, f, sh, recs) =
            parse_records(text).map_err(|e| error(st, format!("{}: {e}", path.display())))?;
        if name != st.name {
            return Err(error(
                st,
                format!("{} holds study `{name}`, not `{}`", path.display(), st.name),
            ));
        }
        if f != fp {
            return Err(error(
                st,
                format!(
                    "{} was computed for another version of the model or study",
                    path.display()
                ),
            ));
        }
        if *n_shards.get_or_insert(sh.n) != sh.n {
            return Err(error(
                st,
                "the files come from different numbers of shards".into(),
            ));
        }
        if let Some(other) = seen.insert(sh.k, path.clone()) {
            return Err(error(
                st,
                format!(
                    "shard {} of {} is given twice: {} and {}",
                    sh.k + 1,
                    sh.n,
                    other.display(),
                    path.display()
                ),
            ));
        }
        records.extend(recs);
    }
    let n = n_shards.unwrap_or(1);
    let missing: Vec<String> = (0..n)
        .filter(|k| !seen.contains_key(k))
        .map(|k| (k + 1).to_string())
        .collect();
    if !missing.is_empty() {
        return Err(error(
            st,
            format!("shard {} of {n} is missing", missing.join(", ")),
        ));
    }
    let runner = Runner::new(m, st).map_err(|e| flow_error(st, e))?;
    let n_points = runner.sweep_points().len();
    if let Some(r) = records.iter().find(|r| !runner.fits(r, n_points)) {
        return Err(error(
            st,
            format!(
                "a record (point {}, sample {:?}) does not fit the study: the records file was edited or comes from elsewhere",
                r.point, r.sample
            ),
        ));
    }
    let expected = runner
        .sweep_chunks(&runner.sweep_points())
        .iter()
        .map(Vec::len)
        .sum::<usize>();
    let result = study::assemble(&runner, records);
    if result.records.len() != expected {
        return Err(error(
            st,
            format!(
                "the shards hold {} of the study's {expected} solves: a shard was interrupted; run it again to complete it",
                result.records.len()
            ),
        ));
    }
    Ok(result)
}

/// The files a study writes: `<study>.md`, `<study>.json` and its figures.
pub fn files(r: &StudyResult) -> Vec<(String, String)> {
    let mut out = vec![
        (format!("{}.md", r.study), study::report::markdown(r)),
        (
            format!("{}.json", r.study),
            serde_json::to_string_pretty(&study::report::json(r)).unwrap_or_default() + "\n",
        ),
    ];
    out.extend(study::report::figures(r));
    out
}

/// Writes a study's files into `dir`, each replaced whole ([`replace_file`]): a run stopped
/// while it writes them leaves each file as it was or as it is now, never cut short.
pub fn write(dir: &Path, r: &StudyResult) -> Result<Vec<PathBuf>, WriteError> {
    std::fs::create_dir_all(dir).map_err(|error| WriteError::CreateDir {
        dir: dir.to_path_buf(),
        error,
    })?;
    let mut paths = Vec::new();
    for (name, text) in files(r) {
        let p = dir.join(&name);
        replace_file(&p, &text).map_err(|error| WriteError::Write {
            path: p.clone(),
            error,
        })?;
        paths.push(p);
    }
    Ok(paths)
}

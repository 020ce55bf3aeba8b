//! BCF issue archives (`.bcfzip`), version 2.1 (the default) or 3.0.
//!
//! [`write_bcf`] turns a [`BcfDocument`] — a list of [`Topic`]s, each saying what to change,
//! where (world rectangles in the IFC's engineering coordinates, metres) and which IFC elements
//! are involved — into an archive that BIMcollab, Solibri and Bonsai open. Per topic it writes
//! `markup.bcf`, an orthogonal top-down `viewpoint.bcfv` with `snapshot.png`, and a perspective
//! `perspective.bcfv`; at the root `bcf.version`, `project.bcfp` and (3.0) `extensions.xml`
//! declaring every topic type, status, priority, label, stage and user the topics use.
//!
//! Invariants: the same document gives the same bytes (GUIDs are derived from content, dates
//! come from the document); every part validates against the official buildingSMART XSDs.

mod camera;
mod guid;
mod markup;
mod visinfo;
pub(crate) mod xml;

use std::io::{Cursor, Write};
use std::path::Path;

use time::OffsetDateTime;
use zip::write::SimpleFileOptions;

use super::{ExportError, write_atomic};

/// Which BCF-XML version to write.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BcfVersion {
    /// BCF 2.1, what most desktop tools read (the default).
    #[default]
    V2_1,
    /// BCF 3.0, with `extensions.xml` and the new markup layout.
    V3_0,
}

impl BcfVersion {
    /// The `VersionId` written to `bcf.version`.
    pub fn id(self) -> &'static str {
        match self {
            BcfVersion::V2_1 => "2.1",
            BcfVersion::V3_0 => "3.0",
        }
    }
}

impl std::str::FromStr for BcfVersion {
    type Err = String;

    fn from_str(s: &str) -> Result<BcfVersion, String> {
        match s {
            "2.1" => Ok(BcfVersion::V2_1),
            "3.0" | "3" => Ok(BcfVersion::V3_0),
            other => Err(format!(
                "unsupported BCF version {other:?} (use 2.1 or 3.0)"
            )),
        }
    }
}

/// A whole BCF archive: the project, the model it refers to and its topics.
#[derive(Clone, Debug)]
pub struct BcfDocument {
    /// The project's name as shown by BCF tools.
    pub project_name: String,
    /// The IFC model the topics refer to.
    pub model: ModelReference,
    /// Who wrote the topics, e.g. `sitefleet`.
    pub author: String,
    /// Creation date of every topic and comment (passed in so that output is reproducible).
    pub created: OffsetDateTime,
    /// The topics, in the order tools should list them.
    pub topics: Vec<Topic>,
}

/// The IFC file the topics annotate, for the markup `Header`.
#[derive(Clone, Debug)]
pub struct ModelReference {
    /// The file name (no directories), e.g. `open_site.ifc`.
    pub filename: String,
    /// The IfcProject's GlobalId, when known.
    pub ifc_project: Option<String>,
    /// The IfcSite's (or another spatial structure element's) GlobalId, when known.
    pub ifc_spatial_element: Option<String>,
}

/// One issue for the coordinator.
#[derive(Clone, Debug)]
pub struct Topic {
    /// What to do and where, e.g. `Improve ground at cells (16,9)–(17,9): conflict hotspot`.
    pub title: String,
    /// Why, with the measured effect.
    pub description: String,
    /// `TopicType`, e.g. `Layout change`.
    pub topic_type: String,
    /// `TopicStatus`, e.g. `Open`.
    pub status: String,
    /// `Priority`, e.g. `High`.
    pub priority: Option<String>,
    /// `Labels`.
    pub labels: Vec<String>,
    /// `Stage`, e.g. `Site setup`.
    pub stage: Option<String>,
    /// Comments carrying the numbers, one per entry, all by the document's author.
    pub comments: Vec<String>,
    /// The world rectangles the topic is about; cameras frame them and `Lines` outline them.
    pub focus: Vec<Rect>,
    /// Ground elevation (metres) at which the outlines are drawn and the cameras aim.
    pub ground_z: f64,
    /// GlobalIds of the IFC elements to select (at least one: some tools drop topics without).
    pub components: Vec<String>,
    /// The snapshot image, PNG bytes, at most 1500 px on its longest side.
    pub snapshot_png: Vec<u8>,
}

/// An axis-aligned rectangle in the model's engineering XY coordinates, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    /// Lower-left corner.
    pub min: [f64; 2],
    /// Upper-right corner.
    pub max: [f64; 2],
}

/// The GUID each topic of `document` gets in the archive, in topic order (derived from the
/// topic's position and content, so a report can link to a topic before or after writing).
pub fn topic_guids(document: &BcfDocument) -> Vec<String> {
    document
        .topics
        .iter()
        .enumerate()
        .map(|(index, topic)| TopicIds::new(index, topic).topic)
        .collect()
}

/// Writes `document` as a BCF archive of `version` to `path`, atomically.
///
/// # Errors
/// [`ExportError::Invalid`] when a topic has no focus rectangle, no component, a non-finite
/// coordinate, an invalid component GlobalId or a snapshot that is not a PNG; [`ExportError::Io`]
/// when the file cannot be written (nothing is left behind then).
pub fn write_bcf(
    path: &Path,
    document: &BcfDocument,
    version: BcfVersion,
) -> Result<(), ExportError> {
    let invalid = |reason: String| ExportError::Invalid {
        path: path.to_path_buf(),
        reason,
    };
    for (index, topic) in document.topics.iter().enumerate() {
        check_topic(topic).map_err(|reason| {
            invalid(format!("topic {} ({:?}): {reason}", index + 1, topic.title))
        })?;
    }
    let bytes = archive(document, version).map_err(|e| invalid(format!("zip: {e}")))?;
    write_atomic(path, &bytes)
}

fn check_topic(topic: &Topic) -> Result<(), String> {
    if topic.title.trim().is_empty() {
        return Err("the title is empty".into());
    }
    if topic.focus.is_empty() {
        return Err("no focus rectangle: the cameras would have nothing to frame".into());
    }
    let finite = topic.ground_z.is_finite()
        && topic
            .focus
            .iter()
            .all(|r| r.min.iter().chain(&r.max).all(|v| v.is_finite()));
    if !finite {
        return Err("a focus coordinate or the ground elevation is not a finite number".into());
    }
    if topic.components.is_empty() {
        return Err("no IFC component selected (BIMcollab and others refuse such topics)".into());
    }
    if let Some(bad) = topic.components.iter().find(|g| !guid::is_ifc_global_id(g)) {
        return Err(format!("{bad:?} is not a 22-character IFC GlobalId"));
    }
    if !topic.snapshot_png.starts_with(b"\x89PNG\r\n\x1a\n") {
        return Err("the snapshot is not a PNG image".into());
    }
    Ok(())
}

/// Builds the zip in memory; topics are small, and the atomic write needs the whole file anyway.
fn archive(document: &BcfDocument, version: BcfVersion) -> zip::result::ZipResult<Vec<u8>> {
    let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
    // A fixed timestamp keeps archives byte-identical across runs.
    let options = SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .last_modified_time(zip::DateTime::default());
    let file =
        |zip: &mut zip::ZipWriter<_>, name: &str, bytes: &[u8]| -> zip::result::ZipResult<()> {
            zip.start_file(name, options)?;
            zip.write_all(bytes)?;
            Ok(())
        };

    file(
        &mut zip,
        "bcf.version",
        markup::version_file(version).as_bytes(),
    )?;
    let project_id = guid::derive(&["project", &document.project_name, &document.model.filename]);
    file(
        &mut zip,
        "project.bcfp",
        markup::project_file(version, &project_id, &document.project_name).as_bytes(),
    )?;
    if version == BcfVersion::V3_0 {
        file(
            &mut zip,
            "extensions.xml",
            markup::extensions_file(document).as_bytes(),
        )?;
    }

    for (index, topic) in document.topics.iter().enumerate() {
        let ids = TopicIds::new(index, topic);
        zip.add_directory(format!("{}/", ids.topic), options)?;
        let markup = markup::markup_file(version, document, topic, index, &ids);
        file(
            &mut zip,
            &format!("{}/markup.bcf", ids.topic),
            markup.as_bytes(),
        )?;
        let framing = camera::Framing::of(&topic.focus, topic.ground_z, camera::SNAPSHOT_ASPECT);
        let ortho = visinfo::viewpoint_file(version, &ids.orthogonal, topic, &framing.orthogonal());
        file(
            &mut zip,
            &format!("{}/viewpoint.bcfv", ids.topic),
            ortho.as_bytes(),
        )?;
        let persp =
            visinfo::viewpoint_file(version, &ids.perspective, topic, &framing.perspective());
        file(
            &mut zip,
            &format!("{}/perspective.bcfv", ids.topic),
            persp.as_bytes(),
        )?;
        file(
            &mut zip,
            &format!("{}/snapshot.png", ids.topic),
            &topic.snapshot_png,
        )?;
    }
    Ok(zip.finish()?.into_inner())
}

/// The GUIDs of one topic and its parts, derived from the topic's content and position.
struct TopicIds {
    topic: String,
    orthogonal: String,
    perspective: String,
    comments: Vec<String>,
}

impl TopicIds {
    fn new(index: usize, topic: &Topic) -> TopicIds {
        let position = index.to_string();
        let topic_guid = guid::derive(&["topic", &position, &topic.title, &topic.description]);
        let part = |name: &str| guid::derive(&[&topic_guid, name]);
        TopicIds {
            orthogonal: part("orthogonal viewpoint"),
            perspective: part("perspective viewpoint"),
            comments: (0..topic.comments.len())
                .map(|i| part(&format!("comment {i}")))
                .collect(),
            topic: topic_guid,
        }
    }
}

#[cfg(test)]
mod tests;

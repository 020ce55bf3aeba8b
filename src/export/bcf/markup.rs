//! The text parts of an archive: `bcf.version`, `project.bcfp`, `extensions.xml`, `markup.bcf`.

use time::format_description::well_known::Rfc3339;

use super::xml::Xml;
use super::{BcfDocument, BcfVersion, Topic, TopicIds};

/// `bcf.version`.
pub(super) fn version_file(version: BcfVersion) -> String {
    let mut xml = Xml::new();
    match version {
        BcfVersion::V2_1 => {
            xml.open("Version", &[("VersionId", Some("2.1"))]);
            xml.leaf("DetailedVersion", "2.1");
            xml.close();
        }
        BcfVersion::V3_0 => {
            xml.empty("Version", &[("VersionId", Some("3.0"))]);
        }
    }
    xml.finish()
}

/// `project.bcfp`: the project's id and name.
pub(super) fn project_file(version: BcfVersion, project_id: &str, name: &str) -> String {
    let mut xml = Xml::new();
    let root = match version {
        BcfVersion::V2_1 => "ProjectExtension",
        BcfVersion::V3_0 => "ProjectInfo",
    };
    xml.open(root, &[]);
    xml.open("Project", &[("ProjectId", Some(project_id))]);
    if !name.trim().is_empty() {
        xml.leaf("Name", name);
    }
    xml.close();
    if version == BcfVersion::V2_1 {
        // Required by the 2.1 schema; we redefine nothing, so it stays empty.
        xml.leaf("ExtensionSchema", "");
    }
    xml.close();
    xml.finish()
}

/// `extensions.xml` (3.0 only): every value the topics use, so receiving tools accept them.
pub(super) fn extensions_file(document: &BcfDocument) -> String {
    let topics = &document.topics;
    let lists: [(&'static str, &'static str, Vec<&str>); 6] = [
        (
            "TopicTypes",
            "TopicType",
            distinct(topics.iter().map(|t| t.topic_type.as_str())),
        ),
        (
            "TopicStatuses",
            "TopicStatus",
            distinct(topics.iter().map(|t| t.status.as_str())),
        ),
        (
            "Priorities",
            "Priority",
            distinct(topics.iter().filter_map(|t| t.priority.as_deref())),
        ),
        (
            "TopicLabels",
            "TopicLabel",
            distinct(
                topics
                    .iter()
                    .flat_map(|t| t.labels.iter().map(String::as_str)),
            ),
        ),
        ("Users", "User", vec![document.author.as_str()]),
        (
            "Stages",
            "Stage",
            distinct(topics.iter().filter_map(|t| t.stage.as_deref())),
        ),
    ];
    let mut xml = Xml::new();
    xml.open("Extensions", &[]);
    for (list, item, values) in &lists {
        if values.is_empty() {
            continue;
        }
        xml.open(list, &[]);
        for value in values {
            xml.leaf(item, value);
        }
        xml.close();
    }
    xml.close();
    xml.finish()
}

/// Non-blank values in first-seen order, each once.
fn distinct<'a>(values: impl Iterator<Item = &'a str>) -> Vec<&'a str> {
    let mut seen = Vec::new();
    for value in values {
        if !value.trim().is_empty() && !seen.contains(&value) {
            seen.push(value);
        }
    }
    seen
}

/// `markup.bcf` for one topic.
pub(super) fn markup_file(
    version: BcfVersion,
    document: &BcfDocument,
    topic: &Topic,
    index: usize,
    ids: &TopicIds,
) -> String {
    // Rfc3339 formatting of an OffsetDateTime only fails for years outside 0..=9999.
    let date = document
        .created
        .format(&Rfc3339)
        .unwrap_or_else(|_| "1970-01-01T00:00:00Z".into());
    let mut xml = Xml::new();
    xml.open("Markup", &[]);
    header(&mut xml, version, document, &date);

    xml.open(
        "Topic",
        &[
            ("Guid", Some(&ids.topic)),
            ("TopicType", Some(&topic.topic_type)),
            ("TopicStatus", Some(&topic.status)),
        ],
    );
    xml.leaf("Title", &topic.title);
    if let Some(priority) = non_blank(topic.priority.as_deref()) {
        xml.leaf("Priority", priority);
    }
    if version == BcfVersion::V2_1 {
        // Deprecated in 3.0; 2.1 tools use it to keep our order.
        xml.leaf("Index", &(index + 1).to_string());
    }
    let labels: Vec<&str> = topic
        .labels
        .iter()
        .map(String::as_str)
        .filter(|l| !l.trim().is_empty())
        .collect();
    match version {
        BcfVersion::V2_1 => {
            for label in &labels {
                xml.leaf("Labels", label);
            }
        }
        BcfVersion::V3_0 if !labels.is_empty() => {
            xml.open("Labels", &[]);
            for label in &labels {
                xml.leaf("Label", label);
            }
            xml.close();
        }
        BcfVersion::V3_0 => {}
    }
    xml.leaf("CreationDate", &date);
    xml.leaf("CreationAuthor", &document.author);
    if let Some(stage) = non_blank(topic.stage.as_deref()) {
        xml.leaf("Stage", stage);
    }
    if let Some(description) = non_blank(Some(&topic.description)) {
        xml.leaf("Description", description);
    }
    if version == BcfVersion::V3_0 {
        if !topic.comments.is_empty() {
            xml.open("Comments", &[]);
            comments(&mut xml, document, topic, ids, &date);
            xml.close();
        }
        xml.open("Viewpoints", &[]);
        viewpoints(&mut xml, "ViewPoint", ids);
        xml.close();
    }
    xml.close();

    if version == BcfVersion::V2_1 {
        comments(&mut xml, document, topic, ids, &date);
        viewpoints(&mut xml, "Viewpoints", ids);
    }
    xml.close();
    xml.finish()
}

fn header(xml: &mut Xml, version: BcfVersion, document: &BcfDocument, date: &str) {
    let model = &document.model;
    let external = match version {
        BcfVersion::V2_1 => "isExternal",
        BcfVersion::V3_0 => "IsExternal",
    };
    xml.open("Header", &[]);
    if version == BcfVersion::V3_0 {
        xml.open("Files", &[]);
    }
    xml.open(
        "File",
        &[
            ("IfcProject", model.ifc_project.as_deref()),
            (
                "IfcSpatialStructureElement",
                model.ifc_spatial_element.as_deref(),
            ),
            (external, Some("true")),
        ],
    );
    xml.leaf("Filename", &model.filename);
    xml.leaf("Date", date);
    xml.close();
    if version == BcfVersion::V3_0 {
        xml.close();
    }
    xml.close();
}

fn comments(xml: &mut Xml, document: &BcfDocument, topic: &Topic, ids: &TopicIds, date: &str) {
    for (text, guid) in topic.comments.iter().zip(&ids.comments) {
        if text.trim().is_empty() {
            continue;
        }
        xml.open("Comment", &[("Guid", Some(guid))]);
        xml.leaf("Date", date);
        xml.leaf("Author", &document.author);
        xml.leaf("Comment", text);
        xml.empty("Viewpoint", &[("Guid", Some(&ids.orthogonal))]);
        xml.close();
    }
}

fn viewpoints(xml: &mut Xml, tag: &'static str, ids: &TopicIds) {
    xml.open(tag, &[("Guid", Some(&ids.orthogonal))]);
    xml.leaf("Viewpoint", "viewpoint.bcfv");
    xml.leaf("Snapshot", "snapshot.png");
    xml.leaf("Index", "0");
    xml.close();
    xml.open(tag, &[("Guid", Some(&ids.perspective))]);
    xml.leaf("Viewpoint", "perspective.bcfv");
    xml.leaf("Index", "1");
    xml.close();
}

fn non_blank(value: Option<&str>) -> Option<&str> {
    value.filter(|v| !v.trim().is_empty())
}

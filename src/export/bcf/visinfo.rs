//! Viewpoint files (`*.bcfv`, VisualizationInfo): camera, selected components, cell outlines.

use super::camera::Camera;
use super::xml::Xml;
use super::{BcfVersion, Topic};

/// Colour of the selected components: a safety orange viewers can tell from model colours.
const HIGHLIGHT: &str = "FF8000";

/// Cell outlines are drawn this far above the ground so that they are not hidden by it.
const LINE_LIFT_M: f64 = 0.2;

/// The VisualizationInfo document for one camera of `topic`.
pub(super) fn viewpoint_file(
    version: BcfVersion,
    guid: &str,
    topic: &Topic,
    camera: &Camera,
) -> String {
    let mut xml = Xml::new();
    xml.open("VisualizationInfo", &[("Guid", Some(guid))]);
    components(&mut xml, version, &topic.components);
    camera_element(&mut xml, version, camera);
    xml.open("Lines", &[]);
    let z = topic.ground_z + LINE_LIFT_M;
    for rect in &topic.focus {
        let corners = [
            [rect.min[0], rect.min[1]],
            [rect.max[0], rect.min[1]],
            [rect.max[0], rect.max[1]],
            [rect.min[0], rect.max[1]],
        ];
        for i in 0..4 {
            let (a, b) = (corners[i], corners[(i + 1) % 4]);
            xml.open("Line", &[]);
            point(&mut xml, "StartPoint", [a[0], a[1], z]);
            point(&mut xml, "EndPoint", [b[0], b[1], z]);
            xml.close();
        }
    }
    xml.close();
    xml.close();
    xml.finish()
}

fn components(xml: &mut Xml, version: BcfVersion, guids: &[String]) {
    let list = |xml: &mut Xml| {
        for guid in guids {
            xml.empty("Component", &[("IfcGuid", Some(guid))]);
        }
    };
    xml.open("Components", &[]);
    if version == BcfVersion::V2_1 {
        xml.empty(
            "ViewSetupHints",
            &[
                ("SpacesVisible", Some("false")),
                ("OpeningsVisible", Some("false")),
            ],
        );
    }
    xml.open("Selection", &[]);
    list(xml);
    xml.close();
    match version {
        // 2.1 requires Visibility; everything stays visible so the site context shows.
        BcfVersion::V2_1 => xml.empty("Visibility", &[("DefaultVisibility", Some("true"))]),
        BcfVersion::V3_0 => {
            xml.open("Visibility", &[("DefaultVisibility", Some("true"))]);
            xml.empty(
                "ViewSetupHints",
                &[
                    ("SpacesVisible", Some("false")),
                    ("OpeningsVisible", Some("false")),
                ],
            );
            xml.close()
        }
    };
    xml.open("Coloring", &[]);
    xml.open("Color", &[("Color", Some(HIGHLIGHT))]);
    if version == BcfVersion::V3_0 {
        xml.open("Components", &[]);
        list(xml);
        xml.close();
    } else {
        list(xml);
    }
    xml.close();
    xml.close();
    xml.close();
}

fn camera_element(xml: &mut Xml, version: BcfVersion, camera: &Camera) {
    let (tag, eye, direction, up) = match camera {
        Camera::Orthogonal {
            eye, direction, up, ..
        } => ("OrthogonalCamera", eye, direction, up),
        Camera::Perspective {
            eye, direction, up, ..
        } => ("PerspectiveCamera", eye, direction, up),
    };
    xml.open(tag, &[]);
    point(xml, "CameraViewPoint", *eye);
    point(xml, "CameraDirection", *direction);
    point(xml, "CameraUpVector", *up);
    let aspect = match camera {
        Camera::Orthogonal { scale, aspect, .. } => {
            xml.number("ViewToWorldScale", *scale);
            aspect
        }
        Camera::Perspective { fov, aspect, .. } => {
            xml.number("FieldOfView", *fov);
            aspect
        }
    };
    if version == BcfVersion::V3_0 {
        xml.number("AspectRatio", *aspect);
    }
    xml.close();
}

fn point(xml: &mut Xml, tag: &'static str, p: [f64; 3]) {
    xml.open(tag, &[]);
    xml.number("X", p[0]).number("Y", p[1]).number("Z", p[2]);
    xml.close();
}

//! Relationships on a small generated model: psets through the type object, classification
//! through the type object, materials, containment and IfcSite's reference point.

use std::path::Path;

use sitefleet::ifc::{Classification, EntityId, Model, PropertyValue};

mod support;

const EXTRA: &str = "#40=IFCBUILDINGELEMENTPROXYTYPE('2YvctVUKr0kugbFTf53O9L',$,'crane type',$,$,(#41),$,$,$,.NOTDEFINED.);
#41=IFCPROPERTYSET('3YvctVUKr0kugbFTf53O9L',$,'Pset_Crane',$,(#42,#43));
#42=IFCPROPERTYSINGLEVALUE('Reach',$,IFCLENGTHMEASURE(45000.),$);
#43=IFCPROPERTYSINGLEVALUE('Label',$,IFCLABEL('T\\X2\\00FC\\X0\\rm'),$);
#44=IFCRELDEFINESBYTYPE('4YvctVUKr0kugbFTf53O9L',$,$,$,(#13),#40);
#45=IFCCLASSIFICATION($,$,$,'Uniclass 2015',$,$,$);
#46=IFCCLASSIFICATIONREFERENCE($,'Pr_70_55_97_88','Tower cranes',#45,$,$);
#47=IFCRELASSOCIATESCLASSIFICATION('5YvctVUKr0kugbFTf53O9L',$,$,$,(#40),#46);
#48=IFCMATERIAL('Steel',$,$);
#49=IFCRELASSOCIATESMATERIAL('6YvctVUKr0kugbFTf53O9L',$,$,$,(#13),#48);
#50=IFCSITE('7YvctVUKr0kugbFTf53O9L',$,'site',$,$,$,$,$,.ELEMENT.,(49,6,0,0),(8,26,11,0),110.,$,$);
#51=IFCRELCONTAINEDINSPATIALSTRUCTURE('8YvctVUKr0kugbFTf53O9L',$,$,$,(#13),#50);
#52=IFCRELAGGREGATES('9YvctVUKr0kugbFTf53O9L',$,$,$,#1,(#50));
#53=IFCPROPERTYSET('AYvctVUKr0kugbFTf53O9L',$,'Pset_Crane',$,(#54));
#54=IFCPROPERTYSINGLEVALUE('Reach',$,IFCLENGTHMEASURE(50000.),$);
#55=IFCRELDEFINESBYPROPERTIES('BYvctVUKr0kugbFTf53O9L',$,$,$,(#13),#53);
ENDSEC;
END-ISO-10303-21;
";

fn model() -> Model {
    let text = support::VALID_BOX_IFC.replace("ENDSEC;\nEND-ISO-10303-21;\n", EXTRA);
    Model::from_bytes(text.as_bytes(), Path::new("crane.ifc")).expect("fixture opens")
}

#[test]
fn occurrence_psets_override_type_psets_and_lengths_are_in_metres() {
    let model = model();
    let crane = model.product(EntityId(13)).expect("proxy");
    let pset = &crane.property_sets["Pset_Crane"];
    assert_eq!(
        pset["Reach"],
        PropertyValue::Real(50.0),
        "the occurrence's 50 000 mm wins over the type's"
    );
    assert_eq!(
        pset["Label"],
        PropertyValue::Text("Türm".into()),
        "inherited from the type, \\X2\\ decoded"
    );
}

#[test]
fn classification_is_inherited_from_the_type_and_materials_are_named() {
    let model = model();
    let crane = model.product(EntityId(13)).expect("proxy");
    assert_eq!(
        crane.classifications,
        vec![Classification {
            system: Some("Uniclass 2015".into()),
            code: "Pr_70_55_97_88".into(),
            name: Some("Tower cranes".into())
        }]
    );
    assert_eq!(crane.materials, vec!["Steel".to_string()]);
    assert_eq!(model.relations().type_of(EntityId(13)), Some(EntityId(40)));
}

#[test]
fn containment_and_site_reference() {
    let model = model();
    assert_eq!(
        model.product(EntityId(13)).and_then(|p| p.parent),
        Some(EntityId(50))
    );
    assert_eq!(model.relations().children_of(EntityId(50)), &[EntityId(13)]);
    assert_eq!(
        model.product(EntityId(50)).and_then(|p| p.parent),
        Some(EntityId(1))
    );
    let site = model
        .georef()
        .and_then(|g| g.site_reference.as_ref())
        .expect("site reference");
    assert!((site.latitude.expect("lat") - 49.1).abs() < 1e-9);
    assert!((site.longitude.expect("lon") - (8.0 + 26.0 / 60.0 + 11.0 / 3600.0)).abs() < 1e-9);
    assert!(
        (site.elevation.expect("elevation") - 0.11).abs() < 1e-12,
        "110 mm"
    );
    assert_eq!(
        model.entities_of_type("IfcProduct"),
        vec![EntityId(13), EntityId(50)]
    );
    let entity = model
        .entity(EntityId(46))
        .expect("classification reference");
    assert_eq!(entity.class, "IfcClassificationReference");
    assert_eq!(entity.text(1), Some("Pr_70_55_97_88"));
}

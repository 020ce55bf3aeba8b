use super::*;

/// A small but complete IFC4 model: project with SI units, a site, one zone element.
pub(crate) const MODEL: &str = "ISO-10303-21;
HEADER;
FILE_DESCRIPTION(('ViewDefinition [ReferenceView_V1.2]'),'2;1');
FILE_NAME('tiny.ifc','2027-01-01T00:00:00',(''),(''),'hand','hand','');
FILE_SCHEMA(('IFC4'));
ENDSEC;
DATA;
#1=IFCPERSON($,'Doe','Jane',$,$,$,$,$);
#2=IFCORGANIZATION($,'Site Co',$,$,$);
#3=IFCPERSONANDORGANIZATION(#1,#2,$);
#4=IFCAPPLICATION(#2,'1.0','hand','hand');
#5=IFCOWNERHISTORY(#3,#4,$,.NOCHANGE.,$,$,$,1700000000);
#6=IFCSIUNIT(*,.LENGTHUNIT.,.MILLI.,.METRE.);
#7=IFCSIUNIT(*,.TIMEUNIT.,$,.SECOND.);
#8=IFCUNITASSIGNMENT((#6,#7));
#9=IFCCARTESIANPOINT((0.,0.,0.));
#10=IFCAXIS2PLACEMENT3D(#9,$,$);
#11=IFCGEOMETRICREPRESENTATIONCONTEXT($,'Model',3,1.E-05,#10,$);
#12=IFCPROJECT('0YvctVUKr0kugbFTf53O9L',#5,'Tiny',$,$,$,$,(#11),#8);
#13=IFCLOCALPLACEMENT($,#10);
#14=IFCSITE('1YvctVUKr0kugbFTf53O9L',#5,'Site',$,$,#13,$,$,.ELEMENT.,$,$,$,$,$);
#15=IFCRELAGGREGATES('2YvctVUKr0kugbFTf53O9L',#5,$,$,#12,(#14));
#16=IFCLOCALPLACEMENT(#13,#10);
#17=IFCSPATIALZONE('3YvctVUKr0kugbFTf53O9L',#5,'Unloading Zone A',$,$,#16,$,$,.CONSTRUCTION.);
#18=IFCRELCONTAINEDINSPATIALSTRUCTURE('0ZvctVUKr0kugbFTf53O9L',#5,$,$,(#17),#14);
ENDSEC;
END-ISO-10303-21;
";

pub(crate) fn target(bytes: &[u8]) -> TargetModel<'_> {
    TargetModel {
        bytes,
        schema: Schema::Ifc4,
        max_id: 18,
        metres_per_unit: 0.001,
        project: EntityId(12),
        owner_history: Some(EntityId(5)),
        site: Some(EntityId(14)),
    }
}

pub(crate) fn schedule() -> Schedule {
    let start = time::macros::datetime!(2027-03-01 07:00);
    let trip = |from: &str, to: &str, start_s: f64, finish_s: f64| Trip {
        from: from.into(),
        to: to.into(),
        start_s,
        finish_s,
        serves: vec![EntityId(17)],
    };
    Schedule {
        name: "sitefleet machine plan".into(),
        project_start: start,
        facts: PlanFacts {
            cell_size_m: 10.0,
            machines_planned: 2,
            machines_held_back: 0,
            sum_of_costs: 57.0,
            makespan_steps: 9,
            solver: "CBS (optimal)".into(),
            optimal: true,
            planning_seconds: 0.004,
        },
        machines: vec![
            MachineRun {
                id: "EX-01".into(),
                kind: "excavator".into(),
                trips: vec![trip("Parking", "Unloading Zone A", 0.0, 32.4)],
            },
            MachineRun {
                id: "DT-02".into(),
                kind: "Tieflader „Süd“".into(),
                trips: vec![
                    trip("Gate", "Unloading Zone A", 0.0, 3700.0),
                    trip("Unloading Zone A", "Gate", 3700.0, 90_061.0),
                ],
            },
        ],
        logistics: vec![LogisticUse {
            element: EntityId(17),
            visits: 3,
            waiting_s: 7.2,
            peak_queue: 2,
        }],
    }
}

fn written() -> (tempfile::TempDir, String) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tiny.sitefleet.ifc");
    let n = write_back(&out, &target(MODEL.as_bytes()), &schedule()).unwrap();
    let text = std::fs::read_to_string(&out).unwrap();
    assert_eq!(text.lines().filter(|l| l.starts_with('#')).count(), 18 + n);
    (dir, text)
}

#[test]
fn the_original_bytes_are_kept_and_new_entities_come_before_the_data_endsec() {
    let (_dir, text) = written();
    let data_end = MODEL.rfind("ENDSEC;").unwrap();
    assert!(text.starts_with(&MODEL[..data_end]));
    assert!(text.ends_with(&MODEL[data_end..]));
    let appended = &text[data_end..text.len() - (MODEL.len() - data_end)];
    let first_id: u32 = appended[1..appended.find('=').unwrap()].parse().unwrap();
    assert_eq!(first_id, 19, "ids continue above the original's highest");
}

#[test]
fn property_sets_land_on_the_site_and_the_logistic_element_in_model_units() {
    let (_dir, text) = written();
    assert!(
        text.contains("IFCPROPERTYSINGLEVALUE('CellSize',$,IFCPOSITIVELENGTHMEASURE(10000.),$)"),
        "mm model"
    );
    assert!(text.contains("IFCPROPERTYSINGLEVALUE('Optimal',$,IFCBOOLEAN(.T.),$)"));
    assert!(text.contains("IFCPROPERTYSINGLEVALUE('PeakQueue',$,IFCINTEGER(2),$)"));
    let rels: Vec<&str> = text
        .lines()
        .filter(|l| l.contains("IFCRELDEFINESBYPROPERTIES"))
        .collect();
    assert_eq!(rels.len(), 2);
    assert!(rels[0].contains(",(#14),"), "{}", rels[0]);
    assert!(rels[1].contains(",(#17),"), "{}", rels[1]);
    assert!(
        text.lines()
            .filter(|l| l.contains("IFCPROPERTYSET("))
            .all(|l| l.contains(",#5,")),
        "owner history reused"
    );
}

#[test]
fn the_schedule_has_summary_and_trip_tasks_with_exact_times() {
    let (_dir, text) = written();
    let count = |keyword: &str| {
        text.lines()
            .filter(|l| l.contains(&format!("={keyword}(")))
            .count()
    };
    assert_eq!(count("IFCWORKSCHEDULE"), 1);
    assert_eq!(count("IFCCONSTRUCTIONEQUIPMENTRESOURCE"), 2);
    assert_eq!(
        count("IFCTASK"),
        2 + 3,
        "one summary per machine plus one task per trip"
    );
    assert_eq!(count("IFCTASKTIME"), 5);
    assert_eq!(count("IFCRELNESTS"), 2);
    assert_eq!(count("IFCRELASSIGNSTOPROCESS"), 3);
    assert_eq!(count("IFCRELASSIGNSTOPRODUCT"), 3);
    assert_eq!(count("IFCRELASSIGNSTOCONTROL"), 2, "schedule and calendar");
    assert_eq!(count("IFCWORKCALENDAR"), 1);
    // 32.4 s rounds to 32 s; the second machine's trips end the next morning.
    assert!(
        text.contains("'PT32S','2027-03-01T07:00:00','2027-03-01T07:00:32'"),
        "{text}"
    );
    assert!(text.contains("'PT23H59M21S','2027-03-01T08:01:40','2027-03-02T08:01:01'"));
    // Its summary task spans both trips.
    assert!(text.contains("'P1DT1H1M1S','2027-03-01T07:00:00','2027-03-02T08:01:01'"));
    // Non-ASCII names are STEP-encoded; the arrow is U+2192.
    assert!(text.contains("\\X2\\2192\\X0\\"));
    assert!(text.is_ascii());
}

#[test]
fn ifc2x3_gets_property_sets_and_a_note_but_no_4d_entities() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("old.ifc");
    let model = TargetModel {
        schema: Schema::Ifc2x3,
        ..target(MODEL.as_bytes())
    };
    write_back(&out, &model, &schedule()).unwrap();
    let text = std::fs::read_to_string(out).unwrap();
    assert!(text.contains("ScheduleNote"));
    assert!(!text.contains("IFCTASK"));
}

#[test]
fn bad_times_and_truncated_models_are_refused_without_writing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.ifc");
    let mut backwards = schedule();
    backwards.machines[0].trips[0].finish_s = -1.0;
    let err = write_back(&out, &target(MODEL.as_bytes()), &backwards)
        .unwrap_err()
        .to_string();
    assert!(err.contains("EX-01") && err.contains("x.ifc"), "{err}");
    let truncated = &MODEL.as_bytes()[..MODEL.find("#18=").unwrap()];
    let err = write_back(&out, &target(truncated), &schedule())
        .unwrap_err()
        .to_string();
    assert!(err.contains("ENDSEC"), "{err}");
    assert!(!out.exists());
}

#[test]
fn durations_are_iso_8601() {
    assert_eq!(iso_duration(0.0), "PT0S");
    assert_eq!(iso_duration(3.6), "PT4S");
    assert_eq!(iso_duration(3600.0), "PT1H");
    assert_eq!(iso_duration(86_400.0), "P1D");
    assert_eq!(iso_duration(90_061.0), "P1DT1H1M1S");
}

#[test]
fn machine_kinds_map_to_equipment_types() {
    assert_eq!(equipment_type("excavator"), ("EARTHMOVING", None));
    assert_eq!(equipment_type("dump_truck"), ("TRANSPORTING", None));
    assert_eq!(equipment_type("mobile_crane"), ("ERECTING", None));
    assert_eq!(equipment_type("drone"), ("USERDEFINED", Some("drone")));
}

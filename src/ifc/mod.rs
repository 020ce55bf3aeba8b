//! The IFC reading layer: opens a STEP file and answers questions about it in metres.

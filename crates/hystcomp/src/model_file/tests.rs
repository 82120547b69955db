//! The reader against hand-written files: the registry, the limits, the
//! envelope's strictness, every kind's defaults and value checks.
use super::*;
use crate::Operator;

#[test]
fn registry_numbers_are_dense_unique_and_named_once() {
    for (i, k) in Kind::ALL.iter().enumerate() {
        assert_eq!(
            k.number() as usize,
            i + 1,
            "{k:?}: numbers are appended in order"
        );
        assert_eq!(Kind::from_name(k.name()), *k);
        assert_eq!(Kind::from_number(k.number()), Some(*k));
    }
    assert_eq!(Kind::from_name("Cascade"), Kind::Other);
    assert_eq!(Kind::from_number(0), Some(Kind::Other));
    assert_eq!(Kind::from_number(Kind::ALL.len() as u32 + 1), None);
}

#[test]
fn scan_counts_structure_outside_strings_only() {
    let s = scan(br#"{"a": "[{:\"]", "b": [[1], {"c": 2}]}"#);
    assert_eq!(s.structures, 7); // { : : [ [ { :
    assert_eq!(s.depth, 3);
}

#[test]
fn limits_are_checked_before_parsing() {
    let deep = "[".repeat(MAX_DEPTH + 1) + &"]".repeat(MAX_DEPTH + 1);
    let e = read(deep.as_bytes()).unwrap_err();
    assert!(
        e.message.contains("nesting deeper than 32"),
        "{}",
        e.message
    );
    let many = "[".to_string() + &"[],".repeat(MAX_STRUCTURES) + "[]]";
    let e = read(many.as_bytes()).unwrap_err();
    assert_eq!(e.code, FileErrorCode::TooLarge);
}

#[test]
fn a_play_file_loads_with_its_defaults() {
    let m = load(br#"{"schema": 1, "kind": "Play", "params": {"r": 0.5}}"#).unwrap();
    match m {
        Model::Play(p) => {
            assert_eq!(p.r(), 0.5);
            assert_eq!(p.initial(), 0.0);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn envelope_strictness() {
    let cases: &[(&str, &str)] = &[
        (
            r#"{"kind": "Play", "params": {"r": 1}}"#,
            "missing field 'schema'",
        ),
        (
            r#"{"schema": 2, "kind": "Play", "params": {"r": 1}}"#,
            "schema: expected 1",
        ),
        (
            r#"{"schema": 1.0, "kind": "Play", "params": {"r": 1}}"#,
            "schema: expected 1",
        ),
        (
            r#"{"schema": true, "kind": "Play", "params": {"r": 1}}"#,
            "schema: expected 1",
        ),
        (
            r#"{"schema": 1, "schema": 1, "kind": "Play", "params": {}}"#,
            "duplicated key",
        ),
        (
            r#"{"schema": 1, "kind": "Play", "params": {"r": 1}, "x": 0}"#,
            "unknown top-level",
        ),
        (
            r#"{"schema": 1, "kind": "Play", "params": {"r": 1, "r": 2}}"#,
            "duplicated key",
        ),
        (
            r#"{"schema": 1, "kind": "Play", "params": {"r": 1, "s": 2}}"#,
            "unknown key",
        ),
        (
            r#"{"schema": 1, "kind": "Play", "params": {}}"#,
            "missing field",
        ),
        (
            r#"{"schema": 1, "kind": "InversePlay", "params": {"thresholds": [0], "weights": [1], "offset": 0}}"#,
            "unknown key",
        ),
        (
            r#"{"schema": 1, "kind": "PrandtlIshlinskii", "params": {"thresholds": [0], "weights": [1], "k": 1, "r": 0}}"#,
            "unknown key",
        ),
        (
            r#"{"schema": 1, "kind": "PrandtlIshlinskii", "params": {"thresholds": [0], "k": 1}}"#,
            "missing field",
        ),
        (
            r#"{"schema": 1, "kind": "Play", "params": {"r": true}}"#,
            "r: invalid type",
        ),
        (
            r#"{"schema": 1, "kind": "Play", "params": [1]}"#,
            "params: expected a dict",
        ),
        (
            r#"{"schema": 1, "kind": 3, "params": {}}"#,
            "kind: expected a string",
        ),
        (
            r#"{"schema": 1, "kind": "Play", "params": {"r": NaN}}"#,
            "non-finite",
        ),
        (
            r#"{"schema": 1, "kind": "Play", "params": {"r": 1e999}}"#,
            "beyond float range",
        ),
        (r#"[1, 2]"#, "expected a dict"),
        (
            r#"{"schema": 1, "kind": "Play", "params": {"r": 1}} x"#,
            "not valid JSON",
        ),
        ("", "not valid JSON"),
    ];
    for (text, want) in cases {
        let e = read(text.as_bytes()).unwrap_err();
        assert!(
            e.message.contains(want),
            "{text}: {:?} lacks {want:?}",
            e.message
        );
    }
}

#[test]
fn values_are_checked_by_the_core_and_name_the_parameter() {
    let e = load(br#"{"schema": 1, "kind": "Play", "params": {"r": -1}}"#).unwrap_err();
    assert_eq!(e.parameter, "r");
    assert_eq!(e.code, FileErrorCode::Invalid);
    let e = load(
        br#"{"schema": 1, "kind": "PrandtlIshlinskii", "params": {"thresholds": [0.2, 0.1], "weights": [1, 1]}}"#,
    )
    .unwrap_err();
    assert_eq!(e.parameter, "thresholds");
    let e = load(
        br#"{"schema": 1, "kind": "Preisach", "params": {"weights": [[1, 0], [1]], "u_min": 0, "u_max": 1}}"#,
    )
    .unwrap_err();
    assert!(e.message.contains("square"), "{}", e.message);
    let e = load(
        br#"{"schema": 1, "kind": "Preisach", "params": {"weights": [[1]], "u_min": 0, "u_max": 1, "density": "x"}}"#,
    )
    .unwrap_err();
    assert_eq!(e.parameter, "density");
    assert!(e.message.contains(r#""cell" or "relay""#), "{}", e.message);
}

#[test]
fn preisach_inverse_holds_a_preisach_forward() {
    let fwd = r#"{"schema": 1, "kind": "Preisach", "params": {"weights": [[1]], "u_min": 0, "u_max": 1}}"#;
    let text =
        format!(r#"{{"schema": 1, "kind": "PreisachInverse", "params": {{"forward": {fwd}}}}}"#);
    let m = load(text.as_bytes()).unwrap();
    assert_eq!(m.kind(), Kind::PreisachInverse);
    let op = m.into_operator().unwrap();
    let mut s = alloc::vec![0.0; op.state_len()];
    op.init_state(&mut s);
    let bad = text.replace("\"Preisach\", \"params\"", "\"Play\", \"params\"");
    let e = read(bad.as_bytes()).unwrap_err();
    assert!(
        e.message.contains("expected a Preisach model"),
        "{}",
        e.message
    );
}

#[test]
fn meta_is_optional_strict_and_checked() {
    let base = r#"{"schema": 1, "kind": "Play", "params": {"r": 1}"#;
    let ok = format!(
        r#"{base}, "meta": {{"input_units": "V", "output_units": "um", "delay": 4, "dt": 1e-4,
           "provenance": {{"source": "run1.csv", "val_e_rms": 0.9}}}}}}"#
    );
    let doc = read(ok.as_bytes()).unwrap();
    let meta = doc.envelope.meta.unwrap();
    assert_eq!(meta.delay, Some(4));
    assert_eq!(meta.provenance.unwrap().val_e_rms, Some(0.9));
    let scanned = format!(
        r#"{base}, "meta": {{"scan": {{"frequency_hz": 25, "lo": 1.5, "hi": 9}},
           "provenance": {{"noise_floor": 0.2, "validation": "5-fold",
           "candidates": [{{"method": "pi", "val_e_rms": 0.8, "params": 5}}]}}}}}}"#
    );
    let meta = read(scanned.as_bytes()).unwrap().envelope.meta.unwrap();
    assert_eq!(meta.scan.unwrap().values(), Ok((25.0, 1.5, 9.0)));
    let prov = meta.provenance.unwrap();
    assert_eq!(prov.noise_floor, Some(0.2));
    assert_eq!(prov.candidates.unwrap()[0].params, Some(5));
    for (meta, want) in [
        (r#"{"colour": 1}"#, "unknown key"),
        (r#"{"delay": -1}"#, "delay"),
        (r#"{"delay": 99999999999}"#, "at most"),
        (r#"{"dt": 0}"#, "dt"),
        (r#"[]"#, "meta: expected a dict"),
        (
            r#"{"scan": {"frequency_hz": 25}}"#,
            "scan: expected frequency_hz, lo and hi",
        ),
        (
            r#"{"scan": {"frequency_hz": 0, "lo": 0, "hi": 1}}"#,
            "scan.frequency_hz",
        ),
        (
            r#"{"scan": {"frequency_hz": 25, "lo": 2, "hi": 1}}"#,
            "scan.hi",
        ),
        (
            r#"{"scan": {"frequency_hz": 25, "lo": 0, "hi": 1, "x": 1}}"#,
            "unknown key",
        ),
        (
            r#"{"provenance": {"noise_floor": -1}}"#,
            "provenance.noise_floor",
        ),
        (
            r#"{"provenance": {"candidates": [{"method": "pi", "cv_se": -0.1}]}}"#,
            "provenance.candidates.cv_se",
        ),
    ] {
        let text = format!(r#"{base}, "meta": {meta}}}"#);
        let e = read(text.as_bytes()).unwrap_err();
        assert!(e.message.contains(want), "{meta}: {}", e.message);
    }
}

#[test]
fn floats_are_read_bit_for_bit() {
    for x in [
        0.1f64,
        1.0 / 3.0,
        5e-324,
        1.7976931348623157e308,
        -2.2250738585072014e-308,
    ] {
        let text =
            format!(r#"{{"schema": 1, "kind": "Play", "params": {{"r": 1, "initial": {x:?}}}}}"#);
        match load(text.as_bytes()).unwrap() {
            Model::Play(p) => assert_eq!(p.initial().to_bits(), x.to_bits()),
            other => panic!("{other:?}"),
        }
    }
}

/// The fields of a file's params, as a binding receives them (`Debug` of each).
fn fields_of(text: &str) -> std::vec::Vec<(&'static str, std::string::String)> {
    let doc = read(text.as_bytes()).unwrap();
    let mut out = std::vec::Vec::new();
    doc.params
        .unwrap()
        .fields(&mut |name, f| out.push((name, std::format!("{f:?}"))));
    out
}

#[test]
fn fields_are_the_present_serde_fields_in_declaration_order() {
    let pid = r#"{"schema": 1, "kind": "PID", "params":
        {"limits": [null, 2.5], "kp": 1.0, "ki": 0.5, "kd": 0.0, "dt": 0.001}}"#;
    let want = [
        ("kp", "Number(1.0)"),
        ("ki", "Number(0.5)"),
        ("kd", "Number(0.0)"),
        ("dt", "Number(0.001)"),
        ("limits", "OptionalPair([None, Some(2.5)])"),
    ];
    assert_eq!(fields_of(pid), want.map(|(n, f)| (n, f.into())));
    let rc = r#"{"schema": 1, "kind": "RepetitiveControl", "params":
        {"period": 10, "k_rc": 0.5, "q": [0.5, -0.25], "m2": 3}}"#;
    let want = [
        ("period", "Count(10)"),
        ("k_rc", "Number(0.5)"),
        ("q", "Pair([0.5, -0.25])"),
        ("m2", "Count(3)"),
    ];
    assert_eq!(fields_of(rc), want.map(|(n, f)| (n, f.into())));
    let preisach = r#"{"schema": 1, "kind": "Preisach", "params": {"weights": [[1.0, 0.0],
        [0.5, 1.0]], "u_min": -1.0, "u_max": 1.0, "initial": "positive", "strict": true}}"#;
    let want = [
        ("weights", "Grid([[1.0, 0.0], [0.5, 1.0]])"),
        ("u_min", "Number(-1.0)"),
        ("u_max", "Number(1.0)"),
        ("initial", "Str(\"positive\")"),
        ("strict", "Bool(true)"),
    ];
    assert_eq!(fields_of(preisach), want.map(|(n, f)| (n, f.into())));
    let recorded = r#"{"schema": 1, "kind": "Preisach", "params": {"weights": [[1.0]],
        "u_min": 0.0, "u_max": 1.0, "initial": [0.25, 0.5]}}"#;
    assert_eq!(
        fields_of(recorded)[3],
        ("initial", "Array([0.25, 0.5])".into())
    );
    let bw = r#"{"schema": 1, "kind": "BoucWen", "params": {"d": 1.0, "A": 0.5, "beta": 0.1,
        "gamma": 0.0}}"#;
    let names: std::vec::Vec<_> = fields_of(bw).into_iter().map(|(n, _)| n).collect();
    assert_eq!(names, ["d", "A", "beta", "gamma"]);
}

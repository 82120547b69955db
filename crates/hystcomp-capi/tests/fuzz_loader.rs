//! The C model-file loader as untrusted input, through its C ABI:
//! the shared corpus `tests/corpus/model_files` (the Python loader replays the
//! same files), every prefix of every valid file, and proptest over mutated and
//! random bytes (bounded cases). Every call returns a result code, never
//! `HYSTCOMP_RESULT_PANIC` (a panic caught at the boundary) and never crashes;
//! valid files load with the loader of their kind, hostile ones with none.
use std::fs;
use std::mem::MaybeUninit;
use std::path::PathBuf;
use std::ptr;

use hystcomp_capi::*;
use proptest::prelude::*;

fn corpus() -> Vec<(String, Vec<u8>)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/corpus/model_files");
    let mut files: Vec<_> = fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, fs::read(&p).unwrap())
        })
        .collect();
    files.sort();
    assert!(files.len() > 90, "corpus incomplete: {} files", files.len());
    files
}

/// What each loader says about `bytes`, in the order
/// [kind, play, pi, preisach, pid, tf, rc]; handles are freed.
fn outcomes(bytes: &[u8]) -> ([hystcomp_result; 7], hystcomp_model_kind) {
    let (b, n) = (bytes.as_ptr(), bytes.len());
    let mut kind = hystcomp_model_kind::Other;
    let mut out = [hystcomp_result::Ok; 7];
    unsafe {
        out[0] = hystcomp_model_kind_buffer(b, n, &mut kind);
        let mut play = MaybeUninit::<hystcomp_play_params>::uninit();
        out[1] = hystcomp_play_load_buffer(b, n, play.as_mut_ptr());
        let mut pi = MaybeUninit::<hystcomp_pi_params>::uninit();
        out[2] = hystcomp_pi_load_buffer(b, n, pi.as_mut_ptr());
        let mut pre: *mut hystcomp_preisach = ptr::null_mut();
        out[3] = hystcomp_preisach_load_buffer(b, n, &mut pre);
        hystcomp_preisach_free(pre);
        let mut pid = MaybeUninit::<hystcomp_pid_params>::uninit();
        out[4] = hystcomp_pid_load_buffer(b, n, pid.as_mut_ptr());
        let mut tf: *mut hystcomp_tf = ptr::null_mut();
        out[5] = hystcomp_tf_load_buffer(b, n, &mut tf);
        hystcomp_tf_free(tf);
        let mut rc: *mut hystcomp_rc = ptr::null_mut();
        out[6] = hystcomp_rc_load_buffer(b, n, &mut rc);
        hystcomp_rc_free(rc);
        // A failed load leaves no handle behind.
        if out[3] != hystcomp_result::Ok {
            assert!(pre.is_null());
        }
    }
    assert!(
        !out.contains(&hystcomp_result::Panic),
        "a panic was caught at the C boundary: {out:?}"
    );
    (out, kind)
}

/// The loader (index into `outcomes`) that must accept a valid file.
fn loader_of(name: &str) -> Option<usize> {
    let body = name.trim_start_matches("valid_").trim_end_matches(".json");
    match body {
        "play" => Some(1),
        b if b.starts_with("pi_") || b == "inverse_play" => Some(2),
        b if b.starts_with("preisach") => Some(3),
        b if b.starts_with("pid") => Some(4),
        "discrete_tf" => Some(5),
        "rc" => Some(6),
        // kinds the C library does not run
        b if b.starts_with("cascade") || b.starts_with("stage") || b == "ilc" => None,
        other => panic!("no loader known for {other}"),
    }
}

#[test]
fn corpus_replays_through_every_loader() {
    let mut valid = 0;
    let mut accepted_hostile: Vec<String> = Vec::new();
    for (name, bytes) in corpus() {
        let (out, kind) = outcomes(&bytes);
        if name.starts_with("valid_") {
            valid += 1;
            assert_eq!(out[0], hystcomp_result::Ok, "{name}: kind query {out:?}");
            for (i, r) in out.iter().enumerate().skip(1) {
                let want_ok = Some(i) == loader_of(&name);
                assert_eq!(
                    *r == hystcomp_result::Ok,
                    want_ok,
                    "{name}: loader {i} gave {r:?}"
                );
                if !want_ok {
                    assert_eq!(*r, hystcomp_result::WrongKind, "{name}: loader {i}");
                }
            }
            if loader_of(&name).is_none() {
                assert_eq!(kind, hystcomp_model_kind::Other, "{name}");
            }
        } else {
            for (i, r) in out.iter().enumerate().skip(1) {
                if *r == hystcomp_result::Ok {
                    accepted_hostile.push(format!("{name} (loader {i})"));
                }
            }
        }
    }
    assert_eq!(valid, 17);
    assert!(
        accepted_hostile.is_empty(),
        "hostile files accepted: {accepted_hostile:?}"
    );
}

#[test]
fn every_prefix_of_a_valid_file_is_refused() {
    for (name, bytes) in corpus()
        .into_iter()
        .filter(|(n, _)| n.starts_with("valid_"))
    {
        let text = bytes.trim_ascii_end();
        for k in 0..text.len() {
            let (out, _) = outcomes(&text[..k]);
            assert!(
                out.iter().all(|r| *r != hystcomp_result::Ok),
                "{name}: the {k}-byte prefix was accepted: {out:?}"
            );
        }
    }
}

#[test]
fn oversized_and_null_buffers_are_refused_unread() {
    // A length over the limit is refused before the pointer is looked at.
    let mut p = MaybeUninit::<hystcomp_pi_params>::uninit();
    let r = unsafe {
        hystcomp_pi_load_buffer(ptr::null(), HYSTCOMP_MAX_MODEL_BYTES + 1, p.as_mut_ptr())
    };
    assert_eq!(r, hystcomp_result::TooLarge);
    let r = unsafe { hystcomp_pi_load_buffer(ptr::null(), 1, p.as_mut_ptr()) };
    assert_eq!(r, hystcomp_result::NullPointer);
    // Millions of tiny containers are refused before the parser allocates any.
    let many = format!("[{}]", vec!["[]"; HYSTCOMP_MAX_MODEL_STRUCTURES].join(","));
    let (out, _) = outcomes(many.as_bytes());
    assert!(
        out.iter().all(|r| *r == hystcomp_result::TooLarge),
        "{out:?}"
    );
    let keys = format!(
        "{{\"schema\": 1, \"kind\": \"Play\", \"params\": {{\"r\": 0.1}}, \"x\": \"{}\"}}",
        "[{:".repeat(200_000)
    );
    let (out, _) = outcomes(keys.as_bytes());
    assert!(
        out.iter().all(|r| *r == hystcomp_result::ParseError),
        "brackets inside a string are text, not structure: {out:?}"
    );
    // Deep nesting stops in the parser (serde_json's recursion limit).
    let deep = "[".repeat(100_000);
    let (out, _) = outcomes(deep.as_bytes());
    assert!(
        out.iter().all(|r| *r == hystcomp_result::ParseError),
        "{out:?}"
    );
}

/// Byte-level mutations of a valid seed: flips, deletions, insertions of
/// JSON-significant tokens, duplications and splices between seeds.
fn mutate(seeds: &[Vec<u8>], pick: usize, ops: &[(u8, usize, usize, u8)]) -> Vec<u8> {
    const TOKENS: [&[u8]; 14] = [
        b"NaN",
        b"1e999",
        b"-0",
        b"[",
        b"]",
        b"{",
        b"}",
        b",",
        b":",
        b"\"",
        b"null",
        b"true",
        b"\xff",
        b"18446744073709551616",
    ];
    let mut d = seeds[pick % seeds.len()].clone();
    for &(op, at, len, byte) in ops {
        let n = d.len();
        let i = if n == 0 { 0 } else { at % n };
        match op % 5 {
            0 if n > 0 => d[i] ^= 1 << (byte % 8),
            1 if n > 0 => {
                let j = (i + 1 + len % 16).min(n);
                d.drain(i..j);
            }
            2 => {
                let t = TOKENS[byte as usize % TOKENS.len()];
                d.splice(i..i, t.iter().copied());
            }
            3 if n > 0 => {
                let j = (i + 1 + len % 64).min(n);
                let piece = d[i..j].to_vec();
                d.splice(i..i, piece);
            }
            _ => {
                let other = &seeds[(pick + 1 + len) % seeds.len()];
                let j = if other.is_empty() {
                    0
                } else {
                    at % other.len()
                };
                d.truncate(i);
                d.extend_from_slice(&other[j..]);
            }
        }
    }
    d
}

fn seeds() -> Vec<Vec<u8>> {
    corpus()
        .into_iter()
        .filter(|(n, _)| n.starts_with("valid_"))
        .map(|(_, b)| b)
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4000, ..ProptestConfig::default() })]

    #[test]
    fn mutated_seeds_never_panic(
        pick in 0usize..64,
        ops in prop::collection::vec((any::<u8>(), any::<usize>(), any::<usize>(), any::<u8>()), 1..6),
    ) {
        let seeds = seeds();
        let bytes = mutate(&seeds, pick, &ops);
        let (out, kind) = outcomes(&bytes);
        // Whatever loads is a model of the kind the file declares.
        let accepted = out[1..].iter().filter(|r| **r == hystcomp_result::Ok).count();
        prop_assert!(accepted <= 1, "{out:?}");
        if accepted == 1 {
            prop_assert_eq!(out[0], hystcomp_result::Ok);
            prop_assert_ne!(kind, hystcomp_model_kind::Other);
        }
    }

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        let (out, _) = outcomes(&bytes);
        prop_assert!(out[1..].iter().all(|r| *r != hystcomp_result::Ok));
    }
}

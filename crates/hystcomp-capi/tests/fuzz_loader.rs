//! The C model-file loader as untrusted input, through its C ABI:
//! the shared corpus `tests/corpus/model_files` (the Python loader replays the
//! same files), every prefix of every valid file, and proptest over mutated and
//! random bytes (bounded cases). Every call returns a result code, never
//! `HYSTCOMP_RESULT_PANIC` (a panic caught at the boundary) and never crashes;
//! valid files load with the loader of their kind (and, for operators, with
//! the generic operator loader), hostile ones with none. Which kinds there
//! are, and which are operators, is the core's to say (`Kind::ALL`, its
//! reader): nothing here numbers or lists kinds.
mod common;

use std::mem::MaybeUninit;
use std::ptr;

use common::corpus;
use hystcomp::model_file::Kind;
use hystcomp_capi::hystcomp_result as R;
use hystcomp_capi::*;
use proptest::prelude::*;

/// A loader of the C ABI over a buffer (any handle it makes is freed).
type Loader = Box<dyn Fn(&[u8]) -> R>;

/// Fill a caller-allocated struct from a buffer.
fn fixed<T>(load: unsafe extern "C" fn(*const u8, usize, *mut T) -> R) -> impl Fn(&[u8]) -> R {
    move |b| unsafe { load(b.as_ptr(), b.len(), MaybeUninit::<T>::uninit().as_mut_ptr()) }
}

/// Make a handle from a buffer and free it; a failed load leaves no handle.
fn handle<H>(
    load: unsafe extern "C" fn(*const u8, usize, *mut *mut H) -> R,
    free: unsafe extern "C" fn(*mut H),
) -> impl Fn(&[u8]) -> R {
    move |b| unsafe {
        let mut h = ptr::null_mut();
        let r = load(b.as_ptr(), b.len(), &mut h);
        assert_eq!(r == R::Ok, !h.is_null(), "{r:?}");
        free(h);
        r
    }
}

/// The struct or handle loader of each kind the core runs, by name; a kind
/// with no loader of its own (every operator kind added since the generic
/// handle) loads through `hystcomp_operator_load_buffer`.
fn loader_of(kind: Kind) -> Option<&'static str> {
    Some(match kind {
        Kind::Other => return None,
        Kind::Play => "play",
        Kind::PrandtlIshlinskii | Kind::InversePlay => "pi",
        Kind::Preisach | Kind::PreisachInverse => "preisach",
        Kind::Pid => "pid",
        // a creep block loads as the transfer function it is (and as an operator)
        Kind::DiscreteTf | Kind::Creep => "tf",
        Kind::RepetitiveControl => "rc",
        Kind::Controller | Kind::MimoController => "controller",
        _ => OPERATOR,
    })
}

/// Every loader, by name: the struct and handle loaders of `loader_of`, and
/// the generic operator loader.
fn loaders() -> Vec<(&'static str, Loader)> {
    vec![
        ("play", Box::new(fixed(hystcomp_play_load_buffer))),
        ("pi", Box::new(fixed(hystcomp_pi_load_buffer))),
        ("pid", Box::new(fixed(hystcomp_pid_load_buffer))),
        (
            "preisach",
            Box::new(handle(
                hystcomp_preisach_load_buffer,
                hystcomp_preisach_free,
            )),
        ),
        (
            "tf",
            Box::new(handle(hystcomp_tf_load_buffer, hystcomp_tf_free)),
        ),
        (
            "rc",
            Box::new(handle(hystcomp_rc_load_buffer, hystcomp_rc_free)),
        ),
        (
            "controller",
            Box::new(handle(
                hystcomp_controller_load_buffer,
                hystcomp_controller_free,
            )),
        ),
        (
            OPERATOR,
            Box::new(handle(
                hystcomp_operator_load_buffer,
                hystcomp_operator_free,
            )),
        ),
    ]
}

const OPERATOR: &str = "operator";

/// What the kind query and each loader say about `bytes`.
struct Outcome {
    query: R,
    kind: Kind,
    loads: Vec<(&'static str, R)>,
}

impl Outcome {
    fn of(bytes: &[u8]) -> Outcome {
        let mut kind = Kind::Other;
        let query = unsafe { hystcomp_model_kind_buffer(bytes.as_ptr(), bytes.len(), &mut kind) };
        let loads: Vec<_> = loaders().iter().map(|(n, f)| (*n, f(bytes))).collect();
        assert!(
            query != R::Panic && loads.iter().all(|l| l.1 != R::Panic),
            "a panic was caught at the C boundary: {query:?} {loads:?}"
        );
        Outcome { query, kind, loads }
    }

    /// The loaders that accepted the bytes.
    fn accepted(&self) -> Vec<&'static str> {
        self.loads
            .iter()
            .filter(|l| l.1 == R::Ok)
            .map(|l| l.0)
            .collect()
    }
}

/// The loaders that must accept a file, from the core's own reading of it:
/// the loader of its kind, and the operator loader if the core builds an
/// operator from it.
fn expected(bytes: &[u8]) -> Vec<&'static str> {
    let model = hystcomp::model_file::load(bytes).ok();
    let kind = model.as_ref().map_or(Kind::Other, |m| m.kind());
    let mut want: Vec<_> = loader_of(kind).into_iter().collect();
    if model.and_then(|m| m.into_operator()).is_some() && !want.contains(&OPERATOR) {
        want.push(OPERATOR);
    }
    want.sort();
    want
}

#[test]
fn every_kind_has_a_loader_and_a_valid_file() {
    let names: Vec<_> = loaders().iter().map(|l| l.0).collect();
    let valid: Vec<Kind> = corpus()
        .iter()
        .filter(|(n, _)| n.starts_with("valid_"))
        .filter_map(|(_, b)| hystcomp::model_file::load(b).ok().map(|m| m.kind()))
        .collect();
    for &k in Kind::ALL {
        let l = loader_of(k).unwrap_or_else(|| panic!("{k:?} has no loader"));
        assert!(names.contains(&l), "{k:?}: {l}");
        assert!(valid.contains(&k), "no valid corpus file of kind {k:?}");
    }
    for name in names.iter().filter(|n| **n != OPERATOR) {
        assert!(
            Kind::ALL.iter().any(|&k| loader_of(k) == Some(name)),
            "{name} loads no kind"
        );
    }
}

#[test]
fn corpus_replays_through_every_loader() {
    let mut accepted_hostile: Vec<String> = Vec::new();
    for (name, bytes) in corpus() {
        let out = Outcome::of(&bytes);
        let mut accepted = out.accepted();
        accepted.sort();
        if name.starts_with("valid_") {
            assert_eq!(out.query, R::Ok, "{name}: kind query");
            let core = hystcomp::model_file::read(&bytes).unwrap();
            let kind = core.params.map_or(Kind::Other, |p| p.kind());
            assert_eq!(out.kind, kind, "{name}");
            assert_eq!(accepted, expected(&bytes), "{name}: {:?}", out.loads);
            for (loader, r) in &out.loads {
                if !accepted.contains(loader) {
                    assert_eq!(*r, R::WrongKind, "{name}: loader {loader}");
                }
            }
        } else if !accepted.is_empty() {
            accepted_hostile.push(format!("{name} ({accepted:?})"));
        }
    }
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
            let out = Outcome::of(&text[..k]);
            assert!(
                out.accepted().is_empty(),
                "{name}: the {k}-byte prefix was accepted: {:?}",
                out.loads
            );
        }
    }
}

/// Every loader (and the kind query) gives `code` for `bytes`.
fn all_give(bytes: &[u8], code: R, why: &str) {
    let out = Outcome::of(bytes);
    assert_eq!(out.query, code, "{why}");
    for (loader, r) in out.loads {
        assert_eq!(r, code, "{loader}: {why}");
    }
}

#[test]
fn oversized_and_null_buffers_are_refused_unread() {
    // A length over the limit is refused before the pointer is looked at.
    let mut p = MaybeUninit::<hystcomp_pi_params>::uninit();
    let r = unsafe {
        hystcomp_pi_load_buffer(ptr::null(), HYSTCOMP_MAX_MODEL_BYTES + 1, p.as_mut_ptr())
    };
    assert_eq!(r, R::TooLarge);
    let r = unsafe { hystcomp_pi_load_buffer(ptr::null(), 1, p.as_mut_ptr()) };
    assert_eq!(r, R::NullPointer);
    // Millions of tiny containers are refused before the parser allocates any.
    let many = format!("[{}]", vec!["[]"; HYSTCOMP_MAX_MODEL_STRUCTURES].join(","));
    all_give(many.as_bytes(), R::TooLarge, "structures");
    let keys = format!(
        "{{\"schema\": 1, \"kind\": \"Play\", \"params\": {{\"r\": 0.1}}, \"x\": \"{}\"}}",
        "[{:".repeat(200_000)
    );
    let why = "brackets inside a string are text, not structure";
    all_give(keys.as_bytes(), R::ParseError, why);
    // Deep nesting stops in the parser (serde_json's recursion limit).
    all_give("[".repeat(100_000).as_bytes(), R::ParseError, "depth");
}

/// Byte-level mutations of a valid seed: flips, deletions, insertions of
/// JSON-significant tokens, duplications and splices between seeds.
fn mutate(seeds: &[Vec<u8>], pick: usize, ops: &[(u8, usize, usize, u8)]) -> Vec<u8> {
    // JSON-significant tokens, space-separated, and a byte that is not UTF-8.
    const TEXT: &str = r#"NaN 1e999 -0 [ ] { } , : " null true 18446744073709551616"#;
    let tokens: Vec<&[u8]> = TEXT
        .split(' ')
        .map(str::as_bytes)
        .chain([&b"\xff"[..]])
        .collect();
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
                let t = tokens[byte as usize % tokens.len()];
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
        let out = Outcome::of(&bytes);
        // Whatever loads is what the core reads the file as: one struct or
        // handle loader at most, never more lenient than the core, and the
        // operator loader exactly when the core builds an operator.
        let accepted = out.accepted();
        let want = expected(&bytes);
        prop_assert!(accepted.iter().all(|l| want.contains(l)), "{:?} {:?}", accepted, want);
        prop_assert!(accepted.iter().filter(|l| **l != OPERATOR).count() <= 1);
        prop_assert_eq!(accepted.contains(&OPERATOR), want.contains(&OPERATOR));
        if !accepted.is_empty() {
            prop_assert_eq!(out.query, R::Ok);
            prop_assert_ne!(out.kind, Kind::Other);
        }
    }

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        prop_assert!(Outcome::of(&bytes).accepted().is_empty());
    }
}

//! The registry of the model kinds the core runs: each kind's name (its
//! `"kind"` in a model file) and its number (the C ABI's
//! `hystcomp_model_kind`), defined here and nowhere else. The C header's enum
//! is generated from this one (cbindgen reads it), and the bindings and tests
//! ask it for names and numbers. Numbers are part of the C ABI: new kinds are
//! only appended.

/// The registry of model kinds: a kind the core runs, by its name in model
/// files and its number (in C, `hystcomp_model_kind`; numbers are part of the
/// C ABI and new kinds are only appended). `Other` stands for a valid model
/// file of a kind the core does not run (a composite that a binding builds
/// from core kinds, such as the Python package's stages).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    /// A valid hystcomp model file of a kind the core does not run.
    Other = 0,
    /// `"Play"`: the play operator.
    Play = 1,
    /// `"PrandtlIshlinskii"`: a P-I operator (also the exact inverse of one).
    PrandtlIshlinskii = 2,
    /// `"InversePlay"`: Shan & Leang's inverse-play model.
    InversePlay = 3,
    /// `"Preisach"`: a Preisach model.
    Preisach = 4,
    /// `"PreisachInverse"`: the numerical inverse of a Preisach model (the
    /// file holds the forward model).
    PreisachInverse = 5,
    /// `"DiscreteTF"`: a discrete transfer function.
    DiscreteTf = 6,
    /// `"PID"`: the discrete PID.
    Pid = 7,
    /// `"RepetitiveControl"`: the plug-in repetitive controller.
    RepetitiveControl = 8,
}

/// cbindgen:ignore
impl Kind {
    /// Every kind the core runs, in number order (`Other` excluded).
    pub const ALL: &'static [Kind] = &[
        Kind::Play,
        Kind::PrandtlIshlinskii,
        Kind::InversePlay,
        Kind::Preisach,
        Kind::PreisachInverse,
        Kind::DiscreteTf,
        Kind::Pid,
        Kind::RepetitiveControl,
    ];

    /// The kind's name in model files (`""` for `Other`).
    pub const fn name(self) -> &'static str {
        match self {
            Kind::Other => "",
            Kind::Play => "Play",
            Kind::PrandtlIshlinskii => "PrandtlIshlinskii",
            Kind::InversePlay => "InversePlay",
            Kind::Preisach => "Preisach",
            Kind::PreisachInverse => "PreisachInverse",
            Kind::DiscreteTf => "DiscreteTF",
            Kind::Pid => "PID",
            Kind::RepetitiveControl => "RepetitiveControl",
        }
    }

    /// The number of the kind (the C ABI's value).
    pub const fn number(self) -> u32 {
        self as u32
    }

    /// The kind named `name`, or `Other`.
    pub fn from_name(name: &str) -> Kind {
        Kind::ALL
            .iter()
            .copied()
            .find(|k| k.name() == name)
            .unwrap_or(Kind::Other)
    }

    /// The kind numbered `n`, if any (`0` is `Other`).
    pub fn from_number(n: u32) -> Option<Kind> {
        if n == 0 {
            return Some(Kind::Other);
        }
        Kind::ALL.iter().copied().find(|k| k.number() == n)
    }

    /// The names of every core kind, quoted and comma-separated (for messages).
    pub fn names() -> alloc::string::String {
        let mut s = alloc::string::String::new();
        for (i, k) in Kind::ALL.iter().enumerate() {
            if i > 0 {
                s.push_str(", ");
            }
            s.push('"');
            s.push_str(k.name());
            s.push('"');
        }
        s
    }
}

//! The registry of model kinds: how one line per kind, in `lib.rs`, becomes
//! everything the crate holds per kind.
//!
//! A kind is one module (its parameters, validation, state, step, block and
//! inverse, and behind the `serde` feature its model-file params: a
//! [`KindParams`] type, for most kinds a plain serde struct and its build) plus
//! one line of [`kinds!`] in `lib.rs`:
//!
//! ```text
//! /// Doc of the kind's variants.
//! Variant = "name in files", ParamsType => (ModelPayload, ...)
//!     [, linear|nonlinear operator OperatorType] [as mimo MimoType];
//! ```
//!
//! From those lines the macro derives [`Kind`]'s names and order, the schema's
//! `Params` and `Model` enums with their `decode`, `kind`, `fields`, `design`,
//! `build` and `into_operator` (serde), and [`AnyOperator`] with its
//! `kind_name`, `inverse`, `is_linear`, `sample_time` and [`Operator`]
//! dispatch (alloc). `Kind` itself is a literal enum in `lib.rs` (cbindgen
//! reads it from source); the generated `Kind::name` matches on every variant,
//! so a variant without a line (or a line without a variant) does not
//! compile, and a constant check makes the lines follow the variants' numbers.
//!
//! [`KindParams`]: crate::model_file::KindParams
//! [`AnyOperator`]: crate::AnyOperator
//! [`AnyMimo`]: crate::AnyMimo
//! [`Operator`]: crate::Operator
//! [`Kind`]: crate::Kind
//! [`kinds!`]: crate::kinds

/// `true` for `linear`, `false` for `nonlinear` (a registry line's flag).
#[doc(hidden)]
#[macro_export]
macro_rules! __kind_flag {
    (linear) => {
        true
    };
    (nonlinear) => {
        false
    };
}

/// Declare the registry of model kinds: one line per kind, in the order of
/// [`Kind`](crate::Kind)'s numbers (see the [`registry`](crate::registry)
/// module).
#[doc(hidden)]
#[macro_export]
macro_rules! kinds {
    ($(
        $(#[$doc:meta])*
        $kind:ident = $name:literal, $params:ty => ($($payload:ty),+)
            $(, $lin:ident operator $op:ty)? $(as mimo $mimo:ty)?;
    )*) => {
        /// cbindgen:ignore
        impl Kind {
            /// Every kind the core runs, in number order (`Other` excluded).
            pub const ALL: &'static [Kind] = &[$(Kind::$kind),*];

            /// The kind's name in model files (`""` for `Other`).
            pub const fn name(self) -> &'static str {
                match self {
                    Kind::Other => "",
                    $( Kind::$kind => $name, )*
                }
            }
        }

        // The lines follow the variants' numbers: 1, 2, 3, ... (numbers are
        // the C ABI's, so a new kind is appended).
        const _: () = {
            let mut i = 0;
            while i < Kind::ALL.len() {
                assert!(Kind::ALL[i] as usize == i + 1, "registry lines out of number order");
                i += 1;
            }
        };

        /// Any operator of the core (every registered kind that is stepped as
        /// an operator). Dispatch costs one `match` per call; the block form
        /// dispatches once per block.
        #[cfg(feature = "alloc")]
        #[derive(Debug, Clone, PartialEq)]
        pub enum AnyOperator {
            $($(
                #[doc = concat!("`\"", $name, "\"`: a [`", stringify!($op), "`].")]
                $kind($op),
            )?)*
        }

        #[cfg(feature = "alloc")]
        impl AnyOperator {
            /// The operator's name in model files (its kind in the registry).
            pub fn kind_name(&self) -> &'static str {
                // (each arm binds the line's operator type: the repetition
                // over the lines with an operator needs it)
                match self {
                    $($( AnyOperator::$kind(op) => {
                        let _: &$op = op;
                        $name
                    } )?)*
                }
            }

            /// Whether the operator is a linear block (its registry line says
            /// `linear`): a filter a controller may run on its feedback path.
            pub fn is_linear(&self) -> bool {
                match self {
                    $($( AnyOperator::$kind(op) => {
                        let _: &$op = op;
                        $crate::__kind_flag!($lin)
                    } )?)*
                }
            }

            /// The sample time of a linear block that carries one (seconds).
            pub fn sample_time(&self) -> Option<f64> {
                match self {
                    $($( AnyOperator::$kind(p) => {
                        <$op as $crate::OperatorKind>::sample_time(p)
                    } )?)*
                }
            }

            /// The inverse the core offers for this operator (exact, numerical,
            /// or the forward model of an inverse), or the core's `NoInverse`
            /// naming the condition that fails.
            pub fn inverse(&self) -> $crate::error::Result<AnyOperator> {
                match self {
                    $($( AnyOperator::$kind(p) => {
                        <$op as $crate::OperatorKind>::inverse_any(p)
                    } )?)*
                }
            }
        }

        #[cfg(feature = "alloc")]
        impl $crate::operator::Operator for AnyOperator {
            fn state_len(&self) -> usize {
                match self {
                    $($( AnyOperator::$kind(op) => {
                        <$op as $crate::Operator>::state_len(op)
                    } )?)*
                }
            }
            fn init_state(&self, state: &mut [f64]) {
                match self {
                    $($( AnyOperator::$kind(op) => {
                        <$op as $crate::Operator>::init_state(op, state)
                    } )?)*
                }
            }
            #[inline]
            fn step(&self, state: &mut [f64], x: f64) -> f64 {
                match self {
                    $($( AnyOperator::$kind(op) => {
                        <$op as $crate::Operator>::step(op, state, x)
                    } )?)*
                }
            }
            fn step_block(&self, state: &mut [f64], input: &[f64], output: &mut [f64]) {
                match self {
                    $($( AnyOperator::$kind(op) => {
                        <$op as $crate::Operator>::step_block(op, state, input, output)
                    } )?)*
                }
            }
            fn step_block_finite(
                &self,
                state: &mut [f64],
                input: &[f64],
                output: &mut [f64],
            ) -> bool {
                match self {
                    $($( AnyOperator::$kind(op) => {
                        <$op as $crate::Operator>::step_block_finite(op, state, input, output)
                    } )?)*
                }
            }
            fn check_state(&self, state: &[f64]) -> $crate::error::Result<()> {
                match self {
                    $($( AnyOperator::$kind(op) => {
                        <$op as $crate::Operator>::check_state(op, state)
                    } )?)*
                }
            }
            fn input_range(&self) -> Option<(f64, f64)> {
                match self {
                    $($( AnyOperator::$kind(op) => {
                        <$op as $crate::Operator>::input_range(op)
                    } )?)*
                }
            }
        }

        /// Any multi-input multi-output model of the core (every registered
        /// kind stepped as one: its line says `as mimo`). Not an operator:
        /// its samples are vectors. Dispatch costs one `match` per call.
        // (the bindings hold it behind a pointer once; boxing its variants
        // would add an indirection to every step)
        #[cfg(feature = "alloc")]
        #[derive(Debug, Clone, PartialEq)]
        #[allow(clippy::large_enum_variant)]
        pub enum AnyMimo {
            $($(
                #[doc = concat!("`\"", $name, "\"`: a [`", stringify!($mimo), "`].")]
                $kind($mimo),
            )?)*
        }

        #[cfg(feature = "alloc")]
        impl AnyMimo {
            /// The model's name in model files (its kind in the registry).
            pub fn kind_name(&self) -> &'static str {
                match self {
                    $($( AnyMimo::$kind(m) => {
                        let _: &$mimo = m;
                        $name
                    } )?)*
                }
            }
        }

        #[cfg(feature = "alloc")]
        impl $crate::mimo::MimoOperator for AnyMimo {
            fn inputs(&self) -> usize {
                match self { $($( AnyMimo::$kind(m) => <$mimo as $crate::mimo::MimoOperator>::inputs(m), )?)* }
            }
            fn outputs(&self) -> usize {
                match self { $($( AnyMimo::$kind(m) => <$mimo as $crate::mimo::MimoOperator>::outputs(m), )?)* }
            }
            fn state_len(&self) -> usize {
                match self { $($( AnyMimo::$kind(m) => <$mimo as $crate::mimo::MimoOperator>::state_len(m), )?)* }
            }
            fn sample_time(&self) -> f64 {
                match self { $($( AnyMimo::$kind(m) => <$mimo as $crate::mimo::MimoOperator>::sample_time(m), )?)* }
            }
            fn init_state(&self, state: &mut [f64]) {
                match self { $($( AnyMimo::$kind(m) => <$mimo as $crate::mimo::MimoOperator>::init_state(m, state), )?)* }
            }
            #[inline]
            fn step_vec(&self, state: &mut [f64], u: &[f64], y: &mut [f64]) {
                match self { $($( AnyMimo::$kind(m) => <$mimo as $crate::mimo::MimoOperator>::step_vec(m, state, u, y), )?)* }
            }
            fn step_block_vec(&self, state: &mut [f64], input: &[f64], output: &mut [f64]) {
                match self { $($( AnyMimo::$kind(m) => <$mimo as $crate::mimo::MimoOperator>::step_block_vec(m, state, input, output), )?)* }
            }
            fn check_state(&self, state: &[f64]) -> $crate::error::Result<()> {
                match self { $($( AnyMimo::$kind(m) => <$mimo as $crate::mimo::MimoOperator>::check_state(m, state), )?)* }
            }
            fn feeds_through(&self) -> bool {
                match self { $($( AnyMimo::$kind(m) => <$mimo as $crate::mimo::MimoOperator>::feeds_through(m), )?)* }
            }
        }

        /// The model-file side of the registry: `Params` and `Model`, one
        /// variant per kind.
        #[cfg(feature = "serde")]
        pub(crate) mod registered {
            use super::*;
            use $crate::model_file::{Field, FileError, Envelope, KindParams};

            /// The typed params of a model of a core kind.
            #[derive(Debug, Clone, PartialEq)]
            pub enum Params {
                $(
                    #[doc = concat!("`\"", $name, "\"`: see [`", stringify!($params), "`].")]
                    $kind($params),
                )*
            }

            /// A model of a core kind, built and checked.
            #[derive(Debug, Clone)]
            pub enum Model {
                $( $(#[$doc])* $kind($($payload),+), )*
            }

            impl Params {
                /// The typed params of a core kind's envelope, or `None` for a
                /// kind the core does not run. Keys and types are checked here,
                /// values by [`Params::build`].
                pub fn decode(env: &Envelope<'_>) -> Result<Option<Params>, FileError> {
                    let kind = env.kind.as_str();
                    let raw = env.params;
                    Ok(Some(match Kind::from_name(kind) {
                        Kind::Other => return Ok(None),
                        $( Kind::$kind => {
                            Params::$kind(<$params as KindParams>::decode(kind, raw)?)
                        } )*
                    }))
                }

                /// The kind of these params.
                pub fn kind(&self) -> Kind {
                    match self { $( Params::$kind(_) => Kind::$kind, )* }
                }

                /// Call `f` with each field present in the file, in schema order.
                pub fn fields(&self, f: &mut dyn FnMut(&'static str, Field<'_>)) {
                    match self { $( Params::$kind(p) => KindParams::fields(p, f), )* }
                }

                /// The params of kind `kind`'s design `name` from its numeric
                /// arguments ([`KindParams::design`]); `None` when it has none
                /// of that name and argument count.
                pub fn design(
                    kind: Kind,
                    name: &str,
                    args: &[f64],
                ) -> Option<$crate::error::Result<Params>> {
                    match kind {
                        Kind::Other => None,
                        $( Kind::$kind => {
                            let design = <$params as KindParams>::design(name, args);
                            design.map(|r| r.map(Params::$kind))
                        } )*
                    }
                }

                /// Check every value by building the core object.
                pub fn build(&self) -> Result<Model, FileError> {
                    match self { $( Params::$kind(p) => KindParams::build(p, $name), )* }
                }
            }

            impl Model {
                /// The model's kind.
                pub fn kind(&self) -> Kind {
                    match self { $( Model::$kind(..) => Kind::$kind, )* }
                }

                /// The model as an operator, for the kinds that are one.
                pub fn into_operator(self) -> Option<$crate::AnyOperator> {
                    match self {
                        $($( Model::$kind(p) => {
                            Some($crate::AnyOperator::$kind(<$op>::from(p)))
                        } )?)*
                        #[allow(unreachable_patterns)]
                        _ => None,
                    }
                }

                /// Whether the model is a multi-input multi-output one
                /// ([`Model::into_mimo`] gives it).
                pub fn is_mimo(&self) -> bool {
                    match self {
                        $($( Model::$kind(..) => {
                            let _: Option<&$mimo> = None;
                            true
                        } )?)*
                        #[allow(unreachable_patterns)]
                        _ => false,
                    }
                }

                /// The model as a multi-input multi-output model, for the
                /// kinds that are one.
                pub fn into_mimo(self) -> Option<$crate::AnyMimo> {
                    match self {
                        $($( Model::$kind(p) => {
                            Some($crate::AnyMimo::$kind(<$mimo>::from(p)))
                        } )?)*
                        #[allow(unreachable_patterns)]
                        _ => None,
                    }
                }
            }
        }
    };
}

use crate::Kind;

/// cbindgen:ignore
impl Kind {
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
    #[cfg(feature = "alloc")]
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

/// A kind's [`OperatorKind`](crate::OperatorKind) (behind `alloc`) when its
/// inverse is the core's `inverse()`, returned as the `AnyOperator` variant
/// named after `=>`; `dt` adds the sample time held in the kind's `dt` field.
macro_rules! operator_kind {
    ($kind:ident => $variant:ident $(, $dt:ident)?) => {
        #[cfg(feature = "alloc")]
        impl crate::OperatorKind for $kind {
            fn inverse_any(&self) -> crate::error::Result<crate::AnyOperator> {
                Ok(crate::AnyOperator::$variant(self.inverse()?))
            }
            $(
                fn sample_time(&self) -> Option<f64> {
                    Some(self.$dt)
                }
            )?
        }
    };
}

/// A kind's model-file params: a module `file` behind the `serde` feature
/// with the model-file kit in scope, holding the params type and its build,
/// and the params type re-exported from the kind's module. A plain struct
/// gets the serde derives and refuses unknown keys; `params Name;` names a
/// type that its own items declare (as `play_sum_params!` does).
macro_rules! model_file_params {
    (use super::$uses:tt; params $name:ident; $($item:item)*) => {
        #[cfg(feature = "serde")]
        pub use self::file::$name;

        #[cfg(feature = "serde")]
        mod file {
            use super::$uses;
            use crate::model_file::kit::*;

            $($item)*
        }
    };
    (
        use super::$uses:tt;
        $(#[$m:meta])*
        pub struct $name:ident { $($field:tt)* }
        $($item:item)*
    ) => {
        model_file_params! {
            use super::$uses;
            params $name;
            $(#[$m])*
            #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
            #[serde(deny_unknown_fields)]
            pub struct $name { $($field)* }
            $($item)*
        }
    };
}

/// [`Operator`](crate::Operator) for a memoryless kind: no state, each output
/// its `eval` of the input.
macro_rules! memoryless_operator {
    ($kind:ident) => {
        impl Operator for $kind {
            fn state_len(&self) -> usize {
                0
            }

            fn init_state(&self, _state: &mut [f64]) {}

            #[inline]
            fn step(&self, _state: &mut [f64], x: f64) -> f64 {
                self.eval(x)
            }
        }
    };
}

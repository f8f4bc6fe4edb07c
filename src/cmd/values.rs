//! The command line's names for the library's choices. The library's enums know nothing of clap;
//! each has a twin here that clap parses (its variants' doc comments are the `--help` text), and
//! `From` maps the twin onto the library's enum.

use brakeval::export::Format;
use brakeval::sim::{InertiaMode, Surface};
use brakeval::write::mcap::{ChunkCompression, MessageEncoding};

/// A clap `ValueEnum` twin of a library enum with the same unit variants, and its `From`.
macro_rules! value_enum {
    ($(#[$outer:meta])* $arg:ident => $library:ident { $($(#[$doc:meta])* $variant:ident),* $(,)? }) => {
        $(#[$outer])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
        pub enum $arg {
            $($(#[$doc])* $variant),*
        }

        impl From<$arg> for $library {
            fn from(arg: $arg) -> Self {
                match arg {
                    $($arg::$variant => $library::$variant),*
                }
            }
        }
    };
}

value_enum! {
    /// `--format` of metrics, compare and check
    FormatArg => Format {
        /// Aligned text for a terminal
        Table,
        /// One JSON document (stable keys, see README)
        Json,
        /// One JSON object per stop or brake event per line, streamed as each log is done
        Jsonl,
        /// One row per stop; the paper's table columns first (brake events: --events-csv)
        Csv,
        /// A Markdown table
        Md,
    }
}

value_enum! {
    /// `simulate --surface`
    SurfaceArg => Surface {
        /// φ = 0.78, the bare drum
        High,
        /// φ = 0.27, PTFE tape
        Low,
        /// Left wheels high, right wheels low
        Split,
    }
}

value_enum! {
    /// `simulate --inertia`
    InertiaArg => InertiaMode {
        /// Flywheels only, motors free (the paper's Figs. 7a and 15a).
        Mech,
        /// Electromechanical compensation: each motor adds J_E = J_target − J_mech of its quarter's
        /// dynamic load (the paper's method).
        Em,
        /// Every motor makes its drum follow one virtual vehicle driven by the measured drum forces.
        Coupled,
    }
}

value_enum! {
    /// `simulate --compression`
    CompressionArg => ChunkCompression {
        Zstd,
        Lz4,
        None,
    }
}

value_enum! {
    /// `simulate --encoding`
    EncodingArg => MessageEncoding {
        Json,
        Cdr,
        Protobuf,
    }
}

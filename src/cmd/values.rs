//! The command line's names for the library's choices. The library's enums know nothing of clap;
//! each has a twin here that clap parses (its variants' doc comments are the `--help` text), and
//! `From` maps the twin onto the library's enum.

use brakeval::export::Format;
use brakeval::ingest::mcap::write::{ChunkCompression, MessageEncoding};
use brakeval::sim::log::RigKind;
use brakeval::sim::{InertiaMode, Surface};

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

/// `--format` of metrics, summary, compare and check: the library's text formats, and Parquet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FormatArg {
    /// Aligned text for a terminal
    Table,
    /// One JSON document (stable keys, see docs/output.md and docs/compare.md)
    Json,
    /// One JSON object per stop or brake event per line, streamed as each log is done
    Jsonl,
    /// One row per stop; the paper's table columns first (brake events: --events-csv)
    Csv,
    /// A Markdown table
    Md,
    /// A Parquet table, typed columns, for polars, pandas, DuckDB or Spark (needs -o FILE)
    Parquet,
}

impl FormatArg {
    /// The text format; `None` for Parquet, a binary table.
    pub fn text(self) -> Option<Format> {
        Some(match self {
            FormatArg::Table => Format::Table,
            FormatArg::Json => Format::Json,
            FormatArg::Jsonl => Format::Jsonl,
            FormatArg::Csv => Format::Csv,
            FormatArg::Md => Format::Md,
            FormatArg::Parquet => return None,
        })
    }

    /// The text format, or a usage error for Parquet where `command` does not write it.
    pub fn text_for(self, command: &str) -> brakeval::error::Result<Format> {
        self.text().ok_or_else(|| {
            brakeval::error::Error::usage(
                "--format",
                format!("{command} writes no Parquet; use table, json, jsonl, csv or md"),
            )
        })
    }

    /// The Parquet file to write: `-o FILE`, required (Parquet is not for a terminal).
    pub fn parquet_file(
        output: Option<&std::path::Path>,
    ) -> brakeval::error::Result<&std::path::Path> {
        output.ok_or_else(|| {
            brakeval::error::Error::usage(
                "--format parquet",
                "a Parquet table is written to a file: give -o FILE.parquet",
            )
        })
    }
}

value_enum! {
    /// `simulate --rig`: where the stop is driven
    RigArg => RigKind {
        /// The road vehicle on the proving ground
        Road,
        /// The four-wheel double-drum bench
        Bench,
        /// One wheel on its drum pair, μ' set by the placement angle (eq. 3), braked to lock
        Quarter,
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

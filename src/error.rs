//! Errors. Every error is the user's to fix (exit status 2) and says where and how.

use std::fmt;

#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ErrorKind {
    /// The input file is unreadable, malformed or lacks what is needed.
    Input,
    /// The command line or a configuration file is wrong.
    Usage,
    /// An output could not be written.
    Output,
}

/// An error naming the file (or flag) it is about, what is wrong and what would fix it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Error {
    pub kind: ErrorKind,
    /// The file (or flag) concerned.
    pub subject: String,
    pub message: String,
}

impl Error {
    pub fn input(subject: impl Into<String>, message: impl Into<String>) -> Self {
        Error { kind: ErrorKind::Input, subject: subject.into(), message: message.into() }
    }

    pub fn usage(subject: impl Into<String>, message: impl Into<String>) -> Self {
        Error { kind: ErrorKind::Usage, subject: subject.into(), message: message.into() }
    }

    pub fn output(subject: impl Into<String>, message: impl Into<String>) -> Self {
        Error { kind: ErrorKind::Output, subject: subject.into(), message: message.into() }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.subject, self.message)
    }
}

impl std::error::Error for Error {}

pub type Result<T> = std::result::Result<T, Error>;

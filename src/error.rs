//! Errors. Every error is the user's to fix (exit status 2) and says where and how.

use std::fmt;
use std::sync::Arc;

/// What an error is about: the input, the command line or configuration, or an output.
#[non_exhaustive]
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ErrorKind {
    /// The input file is unreadable, malformed or lacks what is needed.
    Input,
    /// The command line or a configuration file is wrong.
    Usage,
    /// An output could not be written.
    Output,
}

/// An error naming the file (or flag) it is about, what is wrong and what would fix it; and,
/// when the library's own message is built on another error (an I/O error, say), that error as
/// its [`source`](std::error::Error::source).
#[derive(Debug, Clone)]
pub struct Error {
    /// What kind of error it is.
    pub kind: ErrorKind,
    /// The file (or flag) concerned.
    pub subject: String,
    /// What is wrong, and what would fix it.
    pub message: String,
    cause: Option<Arc<dyn std::error::Error + Send + Sync>>,
}

/// Two errors are the same when they say the same about the same subject; the cause, whose
/// text the message already carries, is not compared.
impl PartialEq for Error {
    fn eq(&self, other: &Self) -> bool {
        (&self.kind, &self.subject, &self.message) == (&other.kind, &other.subject, &other.message)
    }
}

impl Eq for Error {}

impl Error {
    /// An error in the input file `subject`: unreadable, malformed or lacking what is needed.
    pub fn input(subject: impl Into<String>, message: impl Into<String>) -> Self {
        Error {
            kind: ErrorKind::Input,
            subject: subject.into(),
            message: message.into(),
            cause: None,
        }
    }

    /// An error in the command line or a configuration file; `subject` names the flag or the file.
    pub fn usage(subject: impl Into<String>, message: impl Into<String>) -> Self {
        Error {
            kind: ErrorKind::Usage,
            subject: subject.into(),
            message: message.into(),
            cause: None,
        }
    }

    /// An error writing the output `subject`.
    pub fn output(subject: impl Into<String>, message: impl Into<String>) -> Self {
        Error {
            kind: ErrorKind::Output,
            subject: subject.into(),
            message: message.into(),
            cause: None,
        }
    }
}

impl Error {
    /// This error, with the error it was built on as its source.
    pub fn caused_by(mut self, cause: impl std::error::Error + Send + Sync + 'static) -> Self {
        self.cause = Some(Arc::new(cause));
        self
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.subject, self.message)
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.cause
            .as_deref()
            .map(|cause| cause as &(dyn std::error::Error + 'static))
    }
}

/// A result whose error is an [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

#[cfg(test)]
mod tests {
    use super::*;
    use std::error::Error as _;

    #[test]
    fn an_io_error_underneath_is_the_source() {
        let io = std::fs::read("/nonexistent/brakeval/log.mcap").unwrap_err();
        let e = Error::input("log.mcap", format!("cannot read: {io}")).caused_by(io);
        let source = e.source().expect("a source");
        assert_eq!(
            source.downcast_ref::<std::io::Error>().map(|io| io.kind()),
            Some(std::io::ErrorKind::NotFound)
        );
        assert_eq!(e, Error::input("log.mcap", e.message.clone()));
        assert!(Error::usage("--rate", "must be positive")
            .source()
            .is_none());
    }
}

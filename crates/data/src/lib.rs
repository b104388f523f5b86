//! JIGSAWS (Gao et al., 2014) read exactly as distributed (the synthetic generator
//! that writes the same layout is the `m2v-synth` crate).
//!
//! The parsers are sans-io: they take the text of a file and its name (for
//! errors), so every malformed line is an error naming the file and the line.
//! [`layout`] finds the trials of a dataset root, [`resample`] fixes the exact
//! mapping between video frames, kinematics rows and labels at any rate (the
//! paper uses 3 fps, Sec. IV), [`video`] streams frames through ffmpeg, and
//! [`cache`] writes memory-mapped per-trial frame caches for training.
//!
//! ```
//! use m2v_data::{formats, classes::Gesture};
//!
//! let t = formats::parse_transcription("1 40 G1 \r\n41 90 G3\n", "Suturing_B001.txt")?;
//! let labels = formats::frame_labels(&t, 100);
//! assert_eq!((labels[0], labels[40], labels[95]), (Gesture::G1, Gesture::G3, Gesture::Idle));
//! let err = formats::parse_transcription("5 2 G1\n", "x.txt").unwrap_err();
//! assert_eq!(err.to_string(), "x.txt:1: start 5 is after end 2");
//! # Ok::<(), m2v_data::DataError>(())
//! ```

pub mod bench;
pub mod cache;
pub mod calibrate;
pub mod classes;
pub mod codec;
pub mod formats;
pub mod image;
pub mod layout;
pub mod resample;
pub mod to_bag;
pub mod video;

/// Everything that can go wrong reading or writing data.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DataError {
    /// A line of a text file is malformed.
    #[error("{file}:{line}: {detail}")]
    Line {
        /// The file.
        file: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        detail: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// A video is missing, undecodable, or ffmpeg failed.
    #[error("{file}: {detail}")]
    Video {
        /// The video file.
        file: String,
        /// What happened.
        detail: String,
    },
    /// Something the layout needs is not there.
    #[error("{path}: {detail}")]
    Layout {
        /// The path.
        path: String,
        /// What is missing or wrong.
        detail: String,
    },
    /// A bag could not be written.
    #[error(transparent)]
    Bag(#[from] m2v_bag::BagError),
    /// A message could not be built or encoded.
    #[error(transparent)]
    Msg(#[from] motion2vec_msgs::MsgError),
    /// A compressed image's `format` names no codec the suite decodes.
    #[error(
        "compressed image format {format:?}: expected jpeg or png (image_transport's `ORIG; CODEC compressed FMT`)"
    )]
    ImageFormat {
        /// The format string.
        format: String,
    },
    /// A compressed image could not be encoded or decoded.
    #[error("{codec}: {detail}")]
    Codec {
        /// `jpeg` or `png`.
        codec: &'static str,
        /// What is wrong.
        detail: String,
    },
    /// An output exists and would be overwritten.
    #[error("{path} already exists: refusing to overwrite it")]
    Exists {
        /// The path.
        path: String,
    },
}

/// The error of a malformed line `line` (1-based) of `file`.
pub(crate) fn line_error(file: &str, line: usize) -> impl Fn(String) -> DataError + '_ {
    move |detail| DataError::Line {
        file: file.to_owned(),
        line,
        detail,
    }
}

pub(crate) fn io_err(path: &std::path::Path) -> impl Fn(std::io::Error) -> DataError + '_ {
    move |source| DataError::Io {
        path: path.display().to_string(),
        source,
    }
}

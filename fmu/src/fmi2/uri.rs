//! `fmuResourceLocation`: a URI (RFC 3986) that should name the FMU's `resources` folder.
//!
//! Accepted: `file:///abs/path`, `file://localhost/abs/path`, `file:/abs/path`, with
//! percent-encoded bytes decoded; on Windows `file:///C:/dir` is the folder `C:/dir`. Anything else (another scheme, a remote host, bad escapes) is
//! reported and ignored: the models of this project read no resources, so a missing or unusable
//! location never stops an instantiation.

use std::path::PathBuf;

use crate::file_uri::{file_uri_local_path, FileUriError};

/// The local folder named by a `file:` URI, or why it names none.
pub fn resource_folder(uri: &str) -> Result<PathBuf, String> {
    resource_folder_on(uri, cfg!(windows))
}

/// [`resource_folder`] on Windows (`windows`) or elsewhere.
fn resource_folder_on(uri: &str, windows: bool) -> Result<PathBuf, String> {
    file_uri_local_path(uri, windows)
        .map(PathBuf::from)
        .map_err(|error| match error {
            FileUriError::NotFile => format!("resource location `{uri}` is not a file: URI"),
            FileUriError::RemoteHost(host) => {
                format!("resource location `{uri}` names the remote host `{host}`")
            }
            FileUriError::NotAbsolute => format!("resource location `{uri}` has no absolute path"),
            FileUriError::BadEscape => {
                format!("resource location `{uri}` has an invalid percent-encoding")
            }
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_uri_forms() {
        for uri in [
            "file:///tmp/My%20FMU/resources",
            "file://localhost/tmp/My%20FMU/resources",
            "file:/tmp/My%20FMU/resources",
        ] {
            assert_eq!(
                resource_folder(uri),
                Ok(PathBuf::from("/tmp/My FMU/resources")),
                "{uri}"
            );
        }
    }

    #[test]
    fn a_windows_drive_uri_names_the_drive_folder() {
        // What Windows masters pass (fmpy: Path.as_uri()); "/C:/…" is no Windows path.
        let uri = "file:///C:/Users/Me/AppData/Local/Temp/tmp%201/resources";
        assert_eq!(
            resource_folder_on(uri, true),
            Ok(PathBuf::from(
                "C:/Users/Me/AppData/Local/Temp/tmp 1/resources"
            ))
        );
        assert_eq!(
            resource_folder_on(uri, false),
            Ok(PathBuf::from(
                "/C:/Users/Me/AppData/Local/Temp/tmp 1/resources"
            ))
        );
    }

    #[test]
    fn refused_forms() {
        for uri in [
            "http://x/y",
            "file://server/share",
            "file:relative",
            "file:///a%2",
            "file:///a%zz",
            "",
        ] {
            assert!(resource_folder(uri).is_err(), "{uri}");
        }
    }
}

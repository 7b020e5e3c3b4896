//! Where `terrain.file` points: a path relative to the FMU's resources folder, an absolute path,
//! or a `file:` URI (RFC 8089).
//!
//! The physics does not know FMI: the shell turns `fmuResourceLocation` into a folder and passes
//! it here as `Option<&Path>` (`None` when the importer gave no usable location).

use super::{GridError, GridErrorKind};
use crate::file_uri::{file_uri_local_path, has_drive_letter, FileUriError};
use std::path::{Path, PathBuf};

/// The file `reference` names: `file:///abs/path`, `file://localhost/abs/path` and
/// `file:/abs/path` (percent-escapes decoded; on Windows `file:///C:/dir/x.asc` is `C:/dir/x.asc`),
/// an absolute path as is, and a relative path joined to `resources`. Other URI schemes, remote
/// hosts, an empty reference and a relative path without a resources folder are errors.
pub fn resolve_terrain_file(
    reference: &str,
    resources: Option<&Path>,
) -> Result<PathBuf, GridError> {
    resolve(reference, resources, cfg!(windows))
}

fn error(reference: &str, problem: String) -> GridError {
    GridError::new(GridErrorKind::Path, reference, None, problem)
}

fn resolve(reference: &str, resources: Option<&Path>, windows: bool) -> Result<PathBuf, GridError> {
    let trimmed = reference.trim();
    if trimmed.is_empty() {
        return Err(error(reference, "the file name is empty".to_owned()));
    }
    if let Some(scheme) = uri_scheme(trimmed) {
        if !scheme.eq_ignore_ascii_case("file") {
            return Err(error(
                reference,
                format!("`{scheme}:` URIs are not read; give a path or a file: URI"),
            ));
        }
        return file_uri_path(trimmed, windows).map_err(|problem| error(reference, problem));
    }
    let path = Path::new(trimmed);
    if path.is_absolute() || (windows && has_drive_letter(trimmed)) {
        return Ok(path.to_path_buf());
    }
    match resources {
        Some(folder) => Ok(folder.join(path)),
        None => Err(error(
            reference,
            "a relative path is resolved against the FMU's resources folder, but the importer \
             gave no usable fmuResourceLocation; give an absolute path or a file: URI"
                .to_owned(),
        )),
    }
}

/// The scheme of an RFC 3986 URI (`ALPHA *( ALPHA / DIGIT / "+" / "-" / "." ) ":"`); a single
/// letter is a Windows drive (`C:\x`), not a scheme.
fn uri_scheme(text: &str) -> Option<&str> {
    let colon = text.find(':')?;
    let scheme = text.get(..colon)?;
    let mut bytes = scheme.bytes();
    let starts_alpha = bytes.next().is_some_and(|b| b.is_ascii_alphabetic());
    let rest_valid =
        bytes.all(|b| b.is_ascii_alphanumeric() || b == b'+' || b == b'-' || b == b'.');
    (starts_alpha && rest_valid && scheme.len() > 1).then_some(scheme)
}

fn file_uri_path(uri: &str, windows: bool) -> Result<PathBuf, String> {
    let local = file_uri_local_path(uri, windows).map_err(|error| match error {
        FileUriError::NotFile => "only file: URIs are read".to_owned(),
        FileUriError::RemoteHost(host) => {
            format!("the URI names the remote host `{host}`; only local files are read")
        }
        FileUriError::NotAbsolute => "a file: URI needs an absolute path".to_owned(),
        FileUriError::BadEscape => "the URI has an invalid percent-escape".to_owned(),
    })?;
    Ok(PathBuf::from(local))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths_join_the_resources_folder_or_fail_clearly() {
        let resources = Path::new("/fmus/ForestryChassis/resources");
        assert_eq!(
            resolve("obstacle.asc", Some(resources), false).unwrap(),
            resources.join("obstacle.asc")
        );
        assert_eq!(
            resolve("dem/patch 1.asc", Some(resources), false).unwrap(),
            resources.join("dem/patch 1.asc")
        );
        let error = resolve("obstacle.asc", None, false).unwrap_err();
        assert_eq!(error.kind, GridErrorKind::Path);
        assert!(error.to_string().contains("`obstacle.asc`"), "{error}");
        assert!(error.to_string().contains("resources folder"), "{error}");
    }

    #[test]
    fn absolute_paths_and_file_uris() {
        let resources = Some(Path::new("/r"));
        assert_eq!(
            resolve("/data/dem.asc", resources, false).unwrap(),
            PathBuf::from("/data/dem.asc")
        );
        for uri in [
            "file:///data/My%20DEM.asc",
            "file://localhost/data/My%20DEM.asc",
            "FILE:/data/My%20DEM.asc",
        ] {
            assert_eq!(
                resolve(uri, None, false).unwrap(),
                PathBuf::from("/data/My DEM.asc"),
                "{uri}"
            );
        }
        // Windows drive letters, in a URI and as a path.
        assert_eq!(
            resolve("file:///C:/Terrain/dem.asc", None, true).unwrap(),
            PathBuf::from("C:/Terrain/dem.asc")
        );
        assert_eq!(
            resolve("D:\\dem.asc", None, true).unwrap(),
            PathBuf::from("D:\\dem.asc")
        );
    }

    #[test]
    fn unusable_references_are_errors_naming_them() {
        for (reference, needle) in [
            ("", "empty"),
            ("   ", "empty"),
            ("https://example.org/dem.asc", "`https:` URIs"),
            ("file://server/share/dem.asc", "remote host `server`"),
            ("file:relative/dem.asc", "absolute path"),
            ("file:///bad%zzescape.asc", "percent-escape"),
            ("file:///truncated%2", "percent-escape"),
        ] {
            let error = resolve(reference, Some(Path::new("/r")), false).unwrap_err();
            assert_eq!(error.kind, GridErrorKind::Path);
            assert!(error.to_string().contains(needle), "{reference}: {error}");
        }
    }
}

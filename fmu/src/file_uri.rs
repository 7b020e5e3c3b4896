//! `file:` URIs (RFC 8089) and their percent-escapes (RFC 3986 §2.1): the one reading of them
//! that the FMI shell (`fmuResourceLocation`, `fmi2::uri`) and the terrain (`terrain.file`,
//! `model::terrain`) share. It knows neither FMI nor forestry.
//!
//! Hand-written rather than a dependency: the 40 lines below are all the project needs (local
//! files only, no query or fragment), and the URL crates that would do it pull in IDNA and
//! Unicode tables the FMUs do not otherwise carry.

/// Why a text names no local file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum FileUriError {
    /// The scheme is not `file:` (case-insensitive).
    NotFile,
    /// `file://host/…` with a host other than empty or `localhost`.
    RemoteHost(String),
    /// The path after the authority does not start with `/`.
    NotAbsolute,
    /// A `%` not followed by two hex digits, or escapes that decode to no UTF-8.
    BadEscape,
}

/// The decoded absolute path of a `file:` URI: `file:///abs/path`, `file://localhost/abs/path`
/// and `file:/abs/path`, the scheme in any case. A Windows drive path keeps its leading slash
/// (`/C:/dir`); the caller decides what it means on its platform.
pub fn file_uri_path(uri: &str) -> Result<String, FileUriError> {
    let rest = match uri.get(..5) {
        Some(scheme) if scheme.eq_ignore_ascii_case("file:") => uri.get(5..).unwrap_or(""),
        _ => return Err(FileUriError::NotFile),
    };
    let path = match rest.strip_prefix("//") {
        Some(authority_and_path) => {
            let slash = authority_and_path
                .find('/')
                .unwrap_or(authority_and_path.len());
            let (host, path) = authority_and_path.split_at(slash);
            if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
                return Err(FileUriError::RemoteHost(host.to_owned()));
            }
            path
        }
        None => rest,
    };
    if !path.starts_with('/') {
        return Err(FileUriError::NotAbsolute);
    }
    percent_decode(path).ok_or(FileUriError::BadEscape)
}

/// [`file_uri_path`] as the platform names the file: on Windows (`windows`) the drive path
/// `/C:/dir` is `C:/dir` (RFC 8089 Appendix E.2); elsewhere the decoded path as is.
pub fn file_uri_local_path(uri: &str, windows: bool) -> Result<String, FileUriError> {
    let decoded = file_uri_path(uri)?;
    Ok(match decoded.get(1..) {
        Some(without_slash) if windows && has_drive_letter(without_slash) => {
            without_slash.to_owned()
        }
        _ => decoded,
    })
}

/// Whether `text` starts with a Windows drive (`C:`).
pub fn has_drive_letter(text: &str) -> bool {
    let bytes = text.as_bytes();
    matches!(bytes, [letter, b':', ..] if letter.is_ascii_alphabetic())
}

/// Decodes `%hh` escapes; `None` for a bad escape or a result that is not UTF-8.
pub fn percent_decode(text: &str) -> Option<String> {
    let mut bytes = text.bytes();
    let mut out = Vec::with_capacity(text.len());
    while let Some(byte) = bytes.next() {
        if byte == b'%' {
            let high = char::from(bytes.next()?).to_digit(16)?;
            let low = char::from(bytes.next()?).to_digit(16)?;
            out.push(u8::try_from(high * 16 + low).ok()?);
        } else {
            out.push(byte);
        }
    }
    String::from_utf8(out).ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_three_local_forms_decode_alike() {
        for uri in [
            "file:///tmp/My%20FMU/r%C3%A9sum%C3%A9",
            "file://localhost/tmp/My%20FMU/r%C3%A9sum%C3%A9",
            "FILE:/tmp/My%20FMU/r%C3%A9sum%C3%A9",
            "File://LOCALHOST/tmp/My%20FMU/r%c3%a9sum%c3%a9",
        ] {
            assert_eq!(
                file_uri_path(uri).as_deref(),
                Ok("/tmp/My FMU/résumé"),
                "{uri}"
            );
        }
        assert_eq!(
            file_uri_path("file:///C:/Terrain/dem.asc").as_deref(),
            Ok("/C:/Terrain/dem.asc")
        );
        assert_eq!(
            file_uri_local_path("file:///C:/Terrain/dem%20x.asc", true).as_deref(),
            Ok("C:/Terrain/dem x.asc")
        );
        assert_eq!(
            file_uri_local_path("file:///C:/Terrain/dem.asc", false).as_deref(),
            Ok("/C:/Terrain/dem.asc")
        );
        assert_eq!(
            file_uri_local_path("file:///tmp/dem.asc", true).as_deref(),
            Ok("/tmp/dem.asc")
        );
    }

    #[test]
    fn what_names_no_local_file() {
        for (uri, error) in [
            ("http://x/y", FileUriError::NotFile),
            ("", FileUriError::NotFile),
            ("fil", FileUriError::NotFile),
            (
                "file://server/share",
                FileUriError::RemoteHost("server".to_owned()),
            ),
            ("file:relative", FileUriError::NotAbsolute),
            ("file://", FileUriError::NotAbsolute),
            ("file:///a%2", FileUriError::BadEscape),
            ("file:///a%zz", FileUriError::BadEscape),
            ("file:///a%ff", FileUriError::BadEscape),
        ] {
            assert_eq!(file_uri_path(uri), Err(error), "{uri}");
        }
        assert_eq!(percent_decode("a%2Fb%25").as_deref(), Some("a/b%"));
        assert_eq!(percent_decode("%"), None);
    }
}

//! One FMU on disk: the unpacked tree `target/fmu/<id>/` and the archive `target/fmu/<id>.fmu`.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime};

use crate::describe::FmuDescription;
use crate::docs::html;
use crate::platforms::Platform;

/// One platform's shared library of an FMU.
#[derive(Debug, Clone)]
pub struct Library {
    pub platform: Platform,
    pub bytes: Vec<u8>,
}

/// The model description with a comment naming the platforms inside, after the XML declaration.
///
/// FMI 2.0 has no element for the platforms an FMU carries; a comment tells a reader of the file
/// without changing the model description: the GUID (a hash of the description's content), the
/// one compiled into every binary, stays the same whichever platforms are packaged.
pub fn model_description_with_platforms(xml: &str, platforms: &[Platform]) -> String {
    let comment = format!(
        "<!-- Binaries inside this FMU: {}. -->\n",
        platforms
            .iter()
            .map(|p| format!("binaries/{}/ for {}", p.folder(), p.baseline()))
            .collect::<Vec<_>>()
            .join("; ")
    );
    let split = if xml.starts_with("<?xml") {
        xml.find("?>").map(|end| end + 2)
    } else {
        None
    };
    match split {
        Some(end) => {
            let (declaration, rest) = xml.split_at(end);
            let rest = rest.strip_prefix('\n').unwrap_or(rest);
            format!("{declaration}\n{comment}{rest}")
        }
        None => format!("{comment}{xml}"),
    }
}

/// The files of an FMU archive: path inside the archive and contents, sorted by path so that
/// identical inputs give byte-identical archives.
pub fn archive_files(
    description: &FmuDescription,
    libraries: Vec<Library>,
) -> Vec<(String, Vec<u8>)> {
    let id = &description.info.model_identifier;
    let platforms: Vec<Platform> = libraries.iter().map(|l| l.platform).collect();
    let mut files = vec![
        (
            "modelDescription.xml".to_owned(),
            model_description_with_platforms(&description.model_description_xml, &platforms)
                .into_bytes(),
        ),
        (
            "documentation/index.html".to_owned(),
            html::page(description, &platforms).into_bytes(),
        ),
    ];
    for library in libraries {
        files.push((library.platform.archive_path(id), library.bytes));
    }
    files.sort_by(|a, b| a.0.cmp(&b.0));
    files
}

/// Write `files` below `dir`, which is emptied first (no stale files from an older build).
pub fn write_tree(dir: &Path, files: &[(String, Vec<u8>)]) -> Result<(), String> {
    if dir.exists() {
        fs::remove_dir_all(dir).map_err(|e| format!("cannot remove {}: {e}", dir.display()))?;
    }
    for (name, contents) in files {
        let path = dir.join(name);
        if let Some(parent) = path.parent() {
            fs::create_dir_all(parent)
                .map_err(|e| format!("cannot create {}: {e}", parent.display()))?;
        }
        fs::write(&path, contents).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    Ok(())
}

/// A deflated zip of `files` in their given order, with a fixed timestamp and permissions.
pub fn zip_bytes(files: &[(String, Vec<u8>)]) -> Result<Vec<u8>, String> {
    let timestamp = DateTime::from_date_and_time(2018, 1, 1, 0, 0, 0)
        .map_err(|e| format!("bad archive timestamp: {e}"))?;
    let options = SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        .last_modified_time(timestamp)
        .unix_permissions(0o644);
    let mut writer = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    for (name, contents) in files {
        writer
            .start_file(name.as_str(), options)
            .map_err(|e| format!("zip: cannot add {name}: {e}"))?;
        writer
            .write_all(contents)
            .map_err(|e| format!("zip: cannot write {name}: {e}"))?;
    }
    let cursor = writer
        .finish()
        .map_err(|e| format!("zip: cannot finish the archive: {e}"))?;
    Ok(cursor.into_inner())
}

/// What [`package`] produced.
#[derive(Debug, Clone)]
pub struct Packaged {
    pub archive: PathBuf,
    pub tree: PathBuf,
    pub archive_size: u64,
}

/// The files of an FMU crate's `resources/` folder (flat, sorted), as archive entries
/// `resources/<name>`; none when the crate has no such folder.
pub fn resource_files(crate_dir: &Path) -> Result<Vec<(String, Vec<u8>)>, String> {
    let dir = crate_dir.join("resources");
    if !dir.is_dir() {
        return Ok(Vec::new());
    }
    let mut files = Vec::new();
    let entries = fs::read_dir(&dir).map_err(|e| format!("cannot list {}: {e}", dir.display()))?;
    for entry in entries {
        let path = entry
            .map_err(|e| format!("cannot list {}: {e}", dir.display()))?
            .path();
        if path.is_file() {
            let name = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            let bytes =
                fs::read(&path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
            files.push((format!("resources/{name}"), bytes));
        }
    }
    files.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(files)
}

/// Write the tree and the archive of one FMU into `fmu_dir`, with the built library of each
/// platform and the `resources` files (from [`resource_files`]).
pub fn package(
    fmu_dir: &Path,
    description: &FmuDescription,
    shared_libraries: &[(Platform, PathBuf)],
    resources: Vec<(String, Vec<u8>)>,
) -> Result<Packaged, String> {
    let libraries = shared_libraries
        .iter()
        .map(|(platform, path)| {
            fs::read(path)
                .map(|bytes| Library {
                    platform: *platform,
                    bytes,
                })
                .map_err(|e| format!("cannot read the built library {}: {e}", path.display()))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut files = archive_files(description, libraries);
    files.extend(resources);
    files.sort_by(|a, b| a.0.cmp(&b.0));
    let id = &description.info.model_identifier;
    let tree = fmu_dir.join(id);
    write_tree(&tree, &files)?;
    let archive = fmu_dir.join(format!("{id}.fmu"));
    let bytes = zip_bytes(&files)?;
    fs::write(&archive, &bytes).map_err(|e| format!("cannot write {}: {e}", archive.display()))?;
    Ok(Packaged {
        archive,
        tree,
        archive_size: bytes.len() as u64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::describe::sample;
    use std::io::Read;

    #[test]
    fn archive_holds_the_three_files_sorted_and_deflated() {
        let files = archive_files(
            &sample(),
            vec![
                Library {
                    platform: Platform::Win64,
                    bytes: b"MZ fake".to_vec(),
                },
                Library {
                    platform: Platform::Linux64,
                    bytes: b"\x7fELF fake".to_vec(),
                },
            ],
        );
        let names: Vec<&str> = files.iter().map(|f| f.0.as_str()).collect();
        assert_eq!(
            names,
            [
                "binaries/linux64/Sample.so",
                "binaries/win64/Sample.dll",
                "documentation/index.html",
                "modelDescription.xml"
            ]
        );
        let bytes = zip_bytes(&files).unwrap();
        let mut archive = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
        assert_eq!(archive.len(), 4);
        for (index, (name, contents)) in files.iter().enumerate() {
            let mut entry = archive.by_index(index).unwrap();
            assert_eq!(entry.name(), name);
            assert_eq!(entry.compression(), CompressionMethod::Deflated);
            let mut read = Vec::new();
            entry.read_to_end(&mut read).unwrap();
            assert_eq!(&read, contents);
        }
    }

    #[test]
    fn identical_inputs_give_identical_archives() {
        let library = || {
            vec![Library {
                platform: Platform::Linux64,
                bytes: vec![1, 2, 3],
            }]
        };
        assert_eq!(
            zip_bytes(&archive_files(&sample(), library())).unwrap(),
            zip_bytes(&archive_files(&sample(), library())).unwrap()
        );
    }

    #[test]
    fn the_platforms_comment_follows_the_declaration_and_keeps_the_guid() {
        let xml = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription/>\n";
        let with = model_description_with_platforms(xml, &[Platform::Linux64, Platform::Win64]);
        assert!(with.starts_with("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<!-- Binaries inside this FMU: binaries/linux64/ for x86-64 Linux with glibc 2.17"), "{with}");
        assert!(
            with.contains("; binaries/win64/ for x86-64 Windows"),
            "{with}"
        );
        assert!(with.ends_with("-->\n<fmiModelDescription/>\n"), "{with}");
        // A real FMU's description: the GUID of the packaged file is the one compiled in.
        let describe = crate::fmus::FMUS
            .iter()
            .find_map(|entry| entry.describe)
            .expect("an FMU with an adapter");
        let description = describe().expect("its description");
        let packaged = model_description_with_platforms(
            &description.model_description_xml,
            &[Platform::Linux64],
        );
        assert_eq!(
            crate::describe::guid_of(&packaged).unwrap(),
            crate::describe::guid_of(&description.model_description_xml).unwrap()
        );
    }

    #[test]
    fn package_writes_tree_and_archive_and_removes_stale_files() {
        let dir = std::env::temp_dir().join(format!("tools-package-test-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(dir.join("Sample")).unwrap();
        fs::write(dir.join("Sample/stale.txt"), "old").unwrap();
        let library = dir.join("libsample.so");
        fs::write(&library, b"library bytes").unwrap();
        let packaged = package(
            &dir,
            &sample(),
            &[(Platform::Linux64, library)],
            vec![("resources/terrain.asc".to_owned(), b"ncols 1".to_vec())],
        )
        .unwrap();
        assert_eq!(
            fs::read(dir.join("Sample/resources/terrain.asc")).unwrap(),
            b"ncols 1"
        );
        assert_eq!(packaged.archive, dir.join("Sample.fmu"));
        assert!(!dir.join("Sample/stale.txt").exists());
        assert_eq!(
            fs::read(dir.join("Sample/binaries/linux64/Sample.so")).unwrap(),
            b"library bytes"
        );
        assert_eq!(
            fs::metadata(&packaged.archive).unwrap().len(),
            packaged.archive_size
        );
        fs::remove_dir_all(&dir).unwrap();
    }
}

//! Finding ament packages as `ament_index_python` does: a prefix on `AMENT_PREFIX_PATH` that holds
//! `share/ament_index/resource_index/packages/<pkg>`; our own package also from where `launch` runs.

use std::path::{Path, PathBuf};

/// The package this repository installs (`scripts/install PREFIX`).
pub const OWN_PACKAGE: &str = "plantstereo";

/// The ament index marker of `package` under `prefix`.
pub fn marker(prefix: &Path, package: &str) -> PathBuf {
    prefix
        .join("share/ament_index/resource_index/packages")
        .join(package)
}

/// The first prefix of `ament_prefix_path` (colon-separated, as `AMENT_PREFIX_PATH`) registering
/// `package`; for our own package, else the prefix `launch` itself runs from (see [`own_prefix`]).
pub fn package_prefix(package: &str, ament_prefix_path: Option<&str>) -> anyhow::Result<PathBuf> {
    let search = ament_prefix_path.unwrap_or_default();
    if let Some(prefix) = std::env::split_paths(search)
        .filter(|p| !p.as_os_str().is_empty())
        .find(|p| marker(p, package).is_file())
    {
        return Ok(prefix);
    }
    if package == OWN_PACKAGE {
        if let Some(prefix) = own_prefix() {
            return Ok(prefix);
        }
    }
    anyhow::bail!(
        "package '{package}' not found: no {} under any prefix of AMENT_PREFIX_PATH ({})",
        Path::new("share/ament_index/resource_index/packages")
            .join(package)
            .display(),
        if search.is_empty() {
            "not set".to_owned()
        } else {
            search.to_owned()
        }
    )
}

/// The ament prefix that holds this `launch` executable: `PREFIX/lib/plantstereo/launch` in an
/// install, or the development prefix `scripts/build` lays out beside cargo's output (`target/ament`
/// for `target/release/launch`).
pub fn own_prefix() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    let dir = exe.parent()?;
    let installed = dir
        .parent()
        .filter(|lib| {
            dir.file_name() == Some(OWN_PACKAGE.as_ref()) && lib.file_name() == Some("lib".as_ref())
        })
        .and_then(Path::parent);
    let development = dir.parent().map(|target| target.join("ament"));
    [installed.map(Path::to_path_buf), development]
        .into_iter()
        .flatten()
        .find(|prefix| marker(prefix, OWN_PACKAGE).is_file())
}

/// An executable `name` in the folder of the `launch` executable.
pub fn beside_launch(name: &str) -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    Some(exe.parent()?.join(name)).filter(|p| is_executable(p))
}

/// A regular file with an execute bit.
pub fn is_executable(path: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt as _;
    std::fs::metadata(path).is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
}

/// `pkg` + `exec` of a node: `PREFIX/lib/<pkg>/<exec>` in the package's ament prefix (where `ros2 run`
/// looks), else beside the `launch` executable.
pub fn node_executable(
    package: &str,
    exec: &str,
    ament_prefix_path: Option<&str>,
) -> anyhow::Result<PathBuf> {
    let in_prefix = package_prefix(package, ament_prefix_path);
    if let Ok(prefix) = &in_prefix {
        let path = prefix.join("lib").join(package).join(exec);
        if is_executable(&path) {
            return Ok(path);
        }
    }
    match (beside_launch(exec), in_prefix) {
        (Some(path), _) => Ok(path),
        (None, Ok(prefix)) => anyhow::bail!(
            "node {package}/{exec}: no executable {} (nor beside launch)",
            prefix.join("lib").join(package).join(exec).display()
        ),
        (None, Err(e)) => Err(e.context(format!("node {package}/{exec}: not beside launch either"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packages_are_found_through_the_index_marker() {
        let root = std::env::temp_dir().join(format!("plantstereo-ament-{}", std::process::id()));
        let (a, b) = (root.join("a"), root.join("b"));
        for (prefix, package) in [(&a, "first_pkg"), (&b, "second_pkg"), (&b, "first_pkg")] {
            let m = marker(prefix, package);
            std::fs::create_dir_all(m.parent().unwrap()).unwrap();
            std::fs::write(m, "").unwrap();
        }
        let exe = b.join("lib/second_pkg/talker");
        std::fs::create_dir_all(exe.parent().unwrap()).unwrap();
        std::fs::write(&exe, "#!/bin/sh\n").unwrap();
        let path = format!("{}:{}", a.display(), b.display());
        assert_eq!(package_prefix("first_pkg", Some(&path)).unwrap(), a);
        assert_eq!(package_prefix("second_pkg", Some(&path)).unwrap(), b);
        let err = package_prefix("third_pkg", Some(&path)).unwrap_err().to_string();
        assert!(
            err.contains("package 'third_pkg' not found") && err.contains(&path),
            "{err}"
        );
        // Not executable yet: named in the error.
        let err = node_executable("second_pkg", "talker", Some(&path)).unwrap_err();
        assert!(format!("{err:#}").contains("lib/second_pkg/talker"), "{err:#}");
        use std::os::unix::fs::PermissionsExt as _;
        std::fs::set_permissions(&exe, std::fs::Permissions::from_mode(0o755)).unwrap();
        assert_eq!(node_executable("second_pkg", "talker", Some(&path)).unwrap(), exe);
        std::fs::remove_dir_all(root).unwrap();
    }
}

//! The recent-projects list, kept in the user's configuration folder
//! (`$XDG_CONFIG_HOME/poselab/recent.ron`, else `~/.config/poselab/`).
//! Losing it is harmless, so read and write failures are ignored.

use std::path::{Path, PathBuf};

/// How many recent projects are remembered.
pub const MAX_RECENT: usize = 8;

/// Most recent first, no duplicates.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RecentProjects {
    /// The files.
    pub paths: Vec<PathBuf>,
    store: Option<PathBuf>,
}

impl RecentProjects {
    /// A list that is not persisted (tests, snapshots).
    pub fn in_memory() -> Self {
        Self::default()
    }

    /// The list persisted in the user's configuration folder.
    pub fn from_config_dir() -> Self {
        let dir = std::env::var_os("XDG_CONFIG_HOME")
            .map(PathBuf::from)
            .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".config")));
        let store = dir.map(|d| d.join("poselab").join("recent.ron"));
        let paths = store
            .as_ref()
            .and_then(|s| std::fs::read_to_string(s).ok())
            .and_then(|t| ron::from_str::<Vec<PathBuf>>(&t).ok())
            .unwrap_or_default();
        Self { paths, store }
    }

    /// Puts `path` first.
    pub fn add(&mut self, path: &Path) {
        let path = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
        self.paths.retain(|p| p != &path);
        self.paths.insert(0, path);
        self.paths.truncate(MAX_RECENT);
        if let Some(store) = &self.store {
            if let Some(dir) = store.parent() {
                let _ = std::fs::create_dir_all(dir);
            }
            if let Ok(text) = ron::to_string(&self.paths) {
                let _ = std::fs::write(store, text);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn most_recent_first_without_duplicates() {
        let mut r = RecentProjects::in_memory();
        for i in 0..10 {
            r.add(Path::new(&format!("/nonexistent/p{i}.ron")));
        }
        r.add(Path::new("/nonexistent/p5.ron"));
        assert_eq!(r.paths.len(), MAX_RECENT);
        assert_eq!(r.paths[0], PathBuf::from("/nonexistent/p5.ron"));
        assert_eq!(r.paths.iter().filter(|p| p.ends_with("p5.ron")).count(), 1);
    }
}

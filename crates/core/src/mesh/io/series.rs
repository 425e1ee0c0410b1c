//! Series of frames: many frame files written at once, and the ParaView `.pvd` collection that
//! lists them with their times. The per-frame export of recordings (`hooke export`,
//! `Recording.export` in the Python package) names the files and calls these.
//!
//! Map of the module:
//! - [`write_frames`]: frames that share their cells, one file each, written in parallel.
//! - [`write_pvd`]: the collection file, a `<DataSet timestep=".." file=".."/>` per frame, with
//!   the times in the shortest form that reads back to the same `f64`.

use std::path::{Path, PathBuf};

use nalgebra::Vector3;
use rayon::prelude::*;

use super::frame::{self, Cells, Format, PointField};
use super::{push_f64, write_bytes};
use crate::error::Result;

/// One frame of a series: where it goes, its points and its point data.
#[derive(Clone, Debug)]
pub struct FrameFile<'a> {
    /// The file to write.
    pub path: PathBuf,
    /// The frame's points.
    pub points: &'a [Vector3<f64>],
    /// Vectors per point (VTU only).
    pub point_data: Vec<PointField<'a>>,
}

/// Writes `frames`, which share `cells`, each to its own file in `format`, on all cores. The
/// first error (in frame order) is returned; files of other frames may have been written.
pub fn write_frames(format: Format, cells: &Cells, frames: &[FrameFile]) -> Result<()> {
    let results: Vec<Result<()>> =
        frames.par_iter().map(|f| frame::write(&f.path, format, f.points, cells, &f.point_data)).collect();
    results.into_iter().collect()
}

/// Writes a ParaView collection (`.pvd`) at `path` listing `entries`: a time and a file name,
/// relative to the collection's folder, per frame.
///
/// ```
/// use hooke_core::mesh::io::series;
/// let path = std::env::temp_dir().join(format!("hooke-doc-{}.pvd", std::process::id()));
/// series::write_pvd(&path, &[(0.0, "surface_000000.vtu"), (0.1, "surface_000001.vtu")]).unwrap();
/// let text = std::fs::read_to_string(&path).unwrap();
/// assert!(text.contains("<DataSet timestep=\"0.1\" group=\"\" part=\"0\" file=\"surface_000001.vtu\"/>"));
/// # std::fs::remove_file(&path).unwrap();
/// ```
pub fn write_pvd(path: &Path, entries: &[(f64, &str)]) -> Result<()> {
    let mut out = String::with_capacity(80 * entries.len() + 200);
    out.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n");
    out.push_str("  <Collection>\n");
    for (time, file) in entries {
        out.push_str("    <DataSet timestep=\"");
        push_f64(&mut out, *time);
        out.push_str("\" group=\"\" part=\"0\" file=\"");
        out.push_str(&frame::xml_escape(file));
        out.push_str("\"/>\n");
    }
    out.push_str("  </Collection>\n</VTKFile>\n");
    write_bytes(path, out.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_written_each_to_its_file_and_listed_in_order() {
        let dir = std::env::temp_dir().join(format!("hooke-series-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let a = [Vector3::zeros(), Vector3::x(), Vector3::y()];
        let b = [Vector3::zeros(), Vector3::x() * 0.5, Vector3::y()];
        let tris = [[0u32, 1, 2]];
        let cells = Cells { triangles: &tris, ..Cells::default() };
        let frames: Vec<FrameFile> = [&a[..], &b[..]]
            .iter()
            .enumerate()
            .map(|(k, p)| FrameFile { path: dir.join(format!("f{k}.obj")), points: p, point_data: vec![] })
            .collect();
        write_frames(Format::Obj, &cells, &frames).unwrap();
        let second = std::fs::read_to_string(dir.join("f1.obj")).unwrap();
        assert!(second.contains("v 0.5 0 0\n"), "{second}");
        write_pvd(&dir.join("s.pvd"), &[(0.0, "f0.obj"), (1.0 / 3.0, "a&b.obj")]).unwrap();
        let pvd = std::fs::read_to_string(dir.join("s.pvd")).unwrap();
        let first = pvd.find("timestep=\"0\" group=\"\" part=\"0\" file=\"f0.obj\"").unwrap();
        let next =
            pvd.find("timestep=\"0.3333333333333333\" group=\"\" part=\"0\" file=\"a&amp;b.obj\"").unwrap();
        assert!(first < next);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_first_failing_frame_is_the_error() {
        let a = [Vector3::zeros()];
        let frames = [FrameFile { path: std::env::temp_dir().join("x.obj"), points: &a, point_data: vec![] }];
        let tets = [[0u32, 0, 0, 0]];
        let e = write_frames(Format::Ply, &Cells { tets: &tets, ..Cells::default() }, &frames).unwrap_err();
        assert_eq!(e.to_string(), "ply files hold no tetrahedra; write tets as vtu");
    }
}

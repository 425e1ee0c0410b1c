//! tetrahedralize/{bcc,delaunay}-{0.05,0.02}: spot.obj (the closed cow, from the folder $HOOKE_MESHES) to
//! tets at those spacings; embed/bunny: the Stanford bunny's vertices embedded in its tets.
//! Prints the tet counts and quality once. Without $HOOKE_MESHES the procedural sphere of
//! radius 0.5 stands in for spot and the torus for the bunny.
//!
//! `cargo bench -p hooke-benches --bench mesh`

use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use hooke_core::mesh::{Method, TetrahedralizeOptions, TriMesh, embed, io, shapes, tetrahedralize};

fn shared(name: &str) -> Option<TriMesh> {
    let path = PathBuf::from(std::env::var_os("HOOKE_MESHES")?).join(name);
    io::load_surface(&path).ok()
}

fn bench(c: &mut Criterion) {
    let spot = shared("spot.obj").unwrap_or_else(|| shapes::sphere(0.5, 4).unwrap());
    let bunny = shared("stanford-bunny.obj").unwrap_or_else(|| shapes::torus(0.1, 0.04, 128, 64).unwrap());
    let mut g = c.benchmark_group("tetrahedralize");
    g.sample_size(10);
    for (name, method) in [("bcc", Method::Bcc), ("delaunay", Method::Delaunay)] {
        for spacing in [0.05, 0.02] {
            let o = TetrahedralizeOptions { spacing, method, seed: 0 };
            let t = tetrahedralize(&spot, &o).unwrap();
            println!(
                "spot {name} spacing {spacing}: {} vertices, {} tets, {:?}",
                t.vertices.len(),
                t.tets.len(),
                t.quality()
            );
            g.bench_function(format!("{name}-{spacing}"), |b| b.iter(|| tetrahedralize(&spot, &o).unwrap()));
        }
    }
    g.finish();
    let used: Vec<_> = {
        let mut u = vec![false; bunny.vertices.len()];
        for t in &bunny.triangles {
            for &k in t {
                u[k as usize] = true;
            }
        }
        bunny.vertices.iter().zip(&u).filter(|&(_, &k)| k).map(|(p, _)| *p).collect()
    };
    let tets =
        tetrahedralize(&bunny, &TetrahedralizeOptions { spacing: 0.004, method: Method::Bcc, seed: 0 })
            .unwrap();
    println!("bunny: {} vertices embedded in {} tets", used.len(), tets.tets.len());
    let mut g = c.benchmark_group("embed");
    g.sample_size(10);
    g.bench_function("bunny", |b| b.iter(|| embed(&used, &tets).unwrap()));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

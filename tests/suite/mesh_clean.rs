//! Clean-up and topology on small constructed meshes whose answers are known by hand.

use hkt_track::mesh::clean::{clean, CleanOptions};
use hkt_track::mesh::{shapes, topology, Mesh};

fn tri_pos() -> Vec<[f64; 3]> {
    vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [1.0, 1.0, 0.0],
        [2.0, 0.0, 0.0], // collinear with 0 and 1
        [5.0, 5.0, 5.0], // unreferenced
    ]
}

#[test]
fn drops_are_counted_and_source_index_kept() {
    let faces = vec![
        [0, 1, 2],
        [1, 3, 2],
        [2, 1, 0], // duplicate of the first, other orientation
        [1, 1, 3], // repeated corner
        [0, 1, 4], // collinear: zero area
        [1, 3, 2], // exact duplicate
    ];
    let (m, r) = clean(tri_pos(), faces, &CleanOptions::default());
    assert_eq!(m.faces, vec![[0, 1, 2], [1, 3, 2]]);
    assert_eq!(r.duplicate_faces_dropped, 2);
    assert_eq!(r.degenerate_faces_dropped, 1);
    assert_eq!(r.zero_area_faces_dropped, 1);
    // Vertex 4 became unused when its face went; vertex 5 never was used.
    assert_eq!(r.unreferenced_vertices_dropped, 2);
    assert_eq!(m.source_index, vec![0, 1, 2, 3]);
    assert_eq!((r.output_vertices, r.output_faces), (4, 2));
    assert_eq!(r.boundary_edges, 4);
    assert_eq!(r.boundary_loops, 1);
    assert_eq!(r.faces_dropped(), 4);
}

#[test]
fn remapping_keeps_file_order_and_positions() {
    // Vertex 0 unused: everything shifts down by one, source_index says where from.
    let pos = vec![
        [9.0, 9.0, 9.0],
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    let (m, r) = clean(pos.clone(), vec![[3, 1, 2]], &CleanOptions::default());
    assert_eq!(m.faces, vec![[2, 0, 1]]);
    assert_eq!(m.source_index, vec![1, 2, 3]);
    for (i, &s) in m.source_index.iter().enumerate() {
        assert_eq!(m.positions[i], pos[s as usize]);
    }
    assert_eq!(r.unreferenced_vertices_dropped, 1);
}

#[test]
fn thin_but_real_faces_survive_the_zero_area_test() {
    let pos = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, 1e-9, 0.0]];
    let (m, r) = clean(pos, vec![[0, 1, 2]], &CleanOptions::default());
    assert_eq!(m.face_count(), 1, "height 1e-9 of edge 1 is not zero area");
    assert_eq!(r.zero_area_faces_dropped, 0);
    let pos = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, 1e-14, 0.0]];
    let (_, r) = clean(pos, vec![[0, 1, 2]], &CleanOptions::default());
    assert_eq!(r.zero_area_faces_dropped, 1);
}

#[test]
fn small_components_dropped_but_never_all() {
    let big = shapes::icosphere(1); // 42 vertices
    let small = shapes::translated(&shapes::grid(1, 1), [5.0, 0.0, 0.0]); // 4 vertices
    let u = shapes::union(&[small.clone(), big.clone(), small.clone()]);
    let o = CleanOptions {
        min_component_vertices: 10,
        ..CleanOptions::default()
    };
    let (m, r) = clean(u.positions.clone(), u.faces.clone(), &o);
    assert_eq!(r.small_components_dropped, 2);
    assert_eq!(r.small_component_vertices_dropped, 8);
    assert_eq!(r.small_component_faces_dropped, 4);
    assert_eq!(m.vertex_count(), 42);
    assert_eq!(r.components, 1);
    // The sphere's vertices came after the first grid's four.
    assert_eq!(m.source_index[0], 4);
    assert_eq!(m.positions, big.positions);
    // Every component small: the largest stays.
    let o = CleanOptions {
        min_component_vertices: 1000,
        ..CleanOptions::default()
    };
    let (m, r) = clean(u.positions.clone(), u.faces.clone(), &o);
    assert_eq!(m.vertex_count(), 42);
    assert_eq!(r.small_components_dropped, 2);
    // Default keeps everything.
    let (_, r) = clean(u.positions, u.faces, &CleanOptions::default());
    assert_eq!(r.components, 3);
    assert_eq!(r.component_sizes, vec![42, 4, 4]);
}

#[test]
fn closed_sphere_topology() {
    let m = shapes::icosphere(2);
    let s = topology::summary(&m);
    assert_eq!(s.components, 1);
    assert_eq!(s.boundary_edges, 0);
    assert_eq!(s.boundary_loops, 0);
    assert_eq!(s.non_manifold_edges, 0);
    assert_eq!(s.non_manifold_vertices, 0);
    assert_eq!(s.inconsistent_orientation_edges, 0);
    let e = topology::edges(&m);
    assert_eq!(
        m.vertex_count() as i64 - e.edges.len() as i64 + m.face_count() as i64,
        2
    );
    assert!(topology::boundary_vertices(&m).iter().all(|&b| !b));
    // Flipping one face makes its three edges inconsistent.
    let mut flipped = m.clone();
    flipped.faces[0].swap(1, 2);
    assert_eq!(
        topology::summary(&flipped).inconsistent_orientation_edges,
        3
    );
}

#[test]
fn grid_boundary_loop_walks_the_rim() {
    let (nx, ny) = (5, 3);
    let m = shapes::grid(nx, ny);
    let loops = topology::boundary_loops(&m);
    assert_eq!(loops.len(), 1);
    let lp = &loops[0];
    assert_eq!(lp.len(), 2 * (nx + ny));
    // Consecutive loop vertices (cyclically) are joined by boundary edges.
    let be: std::collections::HashSet<[u32; 2]> =
        topology::boundary_edges(&m).into_iter().collect();
    for k in 0..lp.len() {
        let (a, b) = (lp[k], lp[(k + 1) % lp.len()]);
        assert!(be.contains(&[a.min(b), a.max(b)]), "{a}-{b}");
    }
    let bv = topology::boundary_vertices(&m);
    assert_eq!(bv.iter().filter(|&&b| b).count(), 2 * (nx + ny));
    // Interior vertex (1, 1) is not on the boundary.
    assert!(!bv[nx + 2]);
}

#[test]
fn bowtie_is_one_nonmanifold_vertex_and_one_loop() {
    // Two triangles touching at vertex 0.
    let m = Mesh::new(
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [-1.0, 0.0, 0.0],
            [-1.0, -1.0, 0.0],
        ],
        vec![[0, 1, 2], [0, 3, 4]],
    );
    assert_eq!(topology::non_manifold_vertices(&m), vec![0]);
    assert!(topology::non_manifold_edges(&m).is_empty());
    let loops = topology::boundary_loops(&m);
    assert_eq!(loops.len(), 1, "{loops:?}");
    assert_eq!(loops[0].len(), 6);
    assert_eq!(
        loops[0].iter().filter(|&&v| v == 0).count(),
        2,
        "the pinch is passed twice"
    );
    assert_eq!(topology::components(&m).0, 1);
}

#[test]
fn fin_edge_is_non_manifold() {
    // Three triangles sharing edge 0-1.
    let m = Mesh::new(
        vec![
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.5, 1.0, 0.0],
            [0.5, -1.0, 0.0],
            [0.5, 0.0, 1.0],
        ],
        vec![[0, 1, 2], [1, 0, 3], [0, 1, 4]],
    );
    assert_eq!(topology::non_manifold_edges(&m), vec![[0, 1]]);
    assert!(
        topology::non_manifold_vertices(&m).is_empty(),
        "one fan around 0 and 1"
    );
    let s = topology::summary(&m);
    assert_eq!(s.boundary_edges, 6);
}

#[test]
fn neighbors_are_symmetric_sorted_and_match_edges() {
    let m = shapes::union(&[shapes::icosphere(1), shapes::grid(3, 2)]);
    let adj = topology::vertex_neighbors(&m);
    assert_eq!(adj.len(), m.vertex_count());
    let e = topology::edges(&m);
    assert_eq!(adj.neighbors.len(), 2 * e.edges.len());
    for v in 0..m.vertex_count() {
        let row = adj.of(v);
        assert!(row.windows(2).all(|w| w[0] < w[1]), "sorted, unique");
        for &w in row {
            assert!(adj.of(w as usize).contains(&(v as u32)));
        }
    }
    // Icosphere(1): 12 degree-5 and 30 degree-6 vertices.
    let d5 = (0..42).filter(|&v| adj.degree(v) == 5).count();
    assert_eq!(d5, 12);
    let (count, labels) = topology::components(&m);
    assert_eq!(count, 2);
    assert!(labels[..42].iter().all(|&l| l == 0));
    assert!(labels[42..].iter().all(|&l| l == 1));
    let vf = topology::vertex_faces(&m);
    assert_eq!(vf.neighbors.len(), 3 * m.face_count());
}

#[test]
fn isolated_vertices_are_their_own_components() {
    let mut m = shapes::grid(1, 1);
    m.positions.push([7.0, 7.0, 7.0]);
    m.source_index.push(4);
    let (count, labels) = topology::components(&m);
    assert_eq!(count, 2);
    assert_eq!(labels[4], 1);
}

//! The `/hooke/scene` messages: a `foxglove.SceneUpdate` per scene frame, drawing what
//! [`Draw`] asks for (springs as a line list, body surfaces as triangle lists, particles as
//! spheres) and the obstacles (spheres, planes as thin slabs, static meshes), coloured by body.
//!
//! [`SceneEncoder`] encodes everything that does not change from frame to frame (styles,
//! poses, the index lists) once: a scene update is then its entities' headers, the points
//! written straight from the positions ([`crate::proto::put_points`]), and these bytes. The
//! result is byte for byte what prost writes for the same `SceneUpdate` (a test compares
//! them), at about one pass over the points instead of a `Point3` per point, the index lists
//! rebuilt, and prost's nested length passes.

use foxglove::Encode;
use foxglove::schemas::{
    Color, CubePrimitive, LinePrimitive, Point3, Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive,
    Timestamp, TriangleListPrimitive, Vector3, line_primitive,
};
use hooke_core::{Model, Shape};

use crate::draw::Draw;
use crate::messages::identity_pose;
use crate::proto::{
    encoded, indices_field, len_key, points_field_len, put_len_field, put_points, varint_len,
};

#[cfg(test)]
mod tests;

/// `SceneEntity.lines` and `LinePrimitive.points`, `SceneEntity.triangles` and
/// `TriangleListPrimitive.points`, `SceneUpdate.entities`, `LinePrimitive.indices`,
/// `TriangleListPrimitive.indices`.
const ENTITY_LINES: u64 = 11;
const LINE_POINTS: u64 = 5;
const LINE_INDICES: u64 = 8;
const ENTITY_TRIANGLES: u64 = 12;
const TRIANGLE_POINTS: u64 = 2;
const TRIANGLE_INDICES: u64 = 5;
const UPDATE_ENTITIES: u64 = 2;

/// The colour of every static obstacle.
const OBSTACLE_GREY: Color = Color { r: 0.6, g: 0.6, b: 0.6, a: 0.6 };

/// The colour of the springs' line list, and (opaque) of particles outside every body.
const SPRING_GREY: Color = Color { r: 0.3, g: 0.3, b: 0.35, a: 0.8 };

/// Diameter of a particle's sphere as a fraction of the mean spring rest length.
const PARTICLE_SIZE: f64 = 0.2;

/// Diameter of a particle's sphere [m] in a model without springs.
const PARTICLE_DIAMETER: f64 = 0.02;

/// Encodes the scene updates of one model (see the module doc).
pub(crate) struct SceneEncoder {
    meshes: Vec<MeshEntity>,
    /// A sphere per particle, if drawn: the diameter and each particle's colour.
    particles: Option<(f64, Vec<Color>)>,
    /// Surface vertices of a body without an embedding (its particles), reused.
    scratch: Vec<nalgebra::Vector3<f64>>,
    /// One entity's header, reused.
    head: Vec<u8>,
}

/// A scene entity whose one primitive's points move with the particles.
struct MeshEntity {
    id: String,
    /// Its points: all particles (the line list of springs) or a body's surface vertices.
    body: Option<usize>,
    /// Field of the primitive in `SceneEntity` (lines 11, triangles 12).
    entity_field: u64,
    /// Field of the points in the primitive (lines 5, triangles 2).
    points_field: u64,
    /// The primitive's fields before its points (type, pose, thickness, ...).
    before: Vec<u8>,
    /// The primitive's fields after its points (colour, indices).
    after: Vec<u8>,
}

/// A colour per body (and one for loose springs), from a fixed palette.
fn color(k: usize) -> Color {
    const PALETTE: [(f64, f64, f64); 6] = [
        (0.12, 0.47, 0.71),
        (1.0, 0.5, 0.05),
        (0.17, 0.63, 0.17),
        (0.84, 0.15, 0.16),
        (0.58, 0.4, 0.74),
        (0.55, 0.34, 0.29),
    ];
    let (r, g, b) = PALETTE[k % PALETTE.len()];
    Color { r, g, b, a: 1.0 }
}

/// A position as a protobuf point.
fn point(p: &nalgebra::Vector3<f64>) -> Point3 {
    Point3 { x: p.x, y: p.y, z: p.z }
}

/// The springs the line list draws: every spring, or (`loose_springs`) those with an end
/// outside every body that has a surface (a cloth's springs are drawn by its triangles).
fn line_springs(model: &Model, draw: &Draw) -> Vec<u32> {
    if draw.springs {
        return (0..model.spring_count() as u32).collect();
    }
    if !draw.loose_springs {
        return Vec::new();
    }
    let mut covered = vec![false; model.particle_count()];
    for b in model.bodies().iter().filter(|b| !b.surface_triangles.is_empty()) {
        for &p in &b.particles {
            covered[p as usize] = true;
        }
    }
    (0..model.spring_count() as u32)
        .filter(|&s| {
            let [i, j] = model.springs().ends[s as usize];
            !(covered[i as usize] && covered[j as usize])
        })
        .collect()
}

/// The style of the springs' line list (its points and indices apart).
fn springs_line() -> LinePrimitive {
    LinePrimitive {
        r#type: line_primitive::Type::LineList as i32,
        pose: identity_pose(),
        thickness: 1.5,
        scale_invariant: true,
        color: Some(SPRING_GREY),
        ..Default::default()
    }
}

/// A body's triangle list, its points and indices apart.
fn body_triangles(k: usize) -> TriangleListPrimitive {
    TriangleListPrimitive { pose: identity_pose(), color: Some(color(k)), ..Default::default() }
}

/// The diameter of the particles' spheres and each particle's colour (its body's, else the
/// springs' grey, opaque).
fn particle_style(model: &Model) -> (f64, Vec<Color>) {
    let rest = &model.springs().rest_length;
    let mean = rest.iter().sum::<f64>() / rest.len().max(1) as f64;
    let diameter = if mean > 0.0 { PARTICLE_SIZE * mean } else { PARTICLE_DIAMETER };
    let mut colors = vec![Color { a: 1.0, ..SPRING_GREY }; model.particle_count()];
    for (k, b) in model.bodies().iter().enumerate() {
        for &p in &b.particles {
            colors[p as usize] = color(k);
        }
    }
    (diameter, colors)
}

/// The particles' entity: a sphere of `diameter` per position.
fn particle_entity(
    stamp: Timestamp,
    x: &[nalgebra::Vector3<f64>],
    diameter: f64,
    colors: &[Color],
) -> SceneEntity {
    let mut e = entity(stamp, "particles".into());
    e.spheres = x
        .iter()
        .zip(colors)
        .map(|(p, c)| SpherePrimitive {
            pose: Some(Pose {
                position: Some(Vector3 { x: p.x, y: p.y, z: p.z }),
                orientation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }),
            }),
            size: Some(Vector3 { x: diameter, y: diameter, z: diameter }),
            color: Some(*c),
        })
        .collect();
    e
}

impl SceneEncoder {
    /// The encoder of `model`'s scene with the parts `draw` names.
    pub(crate) fn new(model: &Model, draw: &Draw) -> Self {
        let mut meshes = Vec::new();
        let springs = line_springs(model, draw);
        if !springs.is_empty() {
            let style = springs_line();
            let ends = &model.springs().ends;
            let indices = springs.iter().flat_map(|&s| ends[s as usize]);
            let mut after = encoded(&LinePrimitive { color: style.color, ..Default::default() });
            after.extend(indices_field(LINE_INDICES, &indices.collect::<Vec<_>>()));
            meshes.push(MeshEntity {
                id: "springs".into(),
                body: None,
                entity_field: ENTITY_LINES,
                points_field: LINE_POINTS,
                before: encoded(&LinePrimitive { color: None, ..style }),
                after,
            });
        }
        for (k, body) in model.bodies().iter().enumerate() {
            if !draw.surfaces || body.surface_triangles.is_empty() {
                continue;
            }
            let style = body_triangles(k);
            let mut after = encoded(&TriangleListPrimitive { color: style.color, ..Default::default() });
            let indices = body.surface_triangles.iter().flat_map(|t| t.iter().copied());
            after.extend(indices_field(TRIANGLE_INDICES, &indices.collect::<Vec<_>>()));
            meshes.push(MeshEntity {
                id: format!("body{k}"),
                body: Some(k),
                entity_field: ENTITY_TRIANGLES,
                points_field: TRIANGLE_POINTS,
                before: encoded(&TriangleListPrimitive { color: None, ..style }),
                after,
            });
        }
        let particles = (draw.particles && model.particle_count() > 0).then(|| particle_style(model));
        Self { meshes, particles, scratch: Vec::new(), head: Vec::new() }
    }

    /// Encodes the scene update of positions `x` at `stamp` into `buf` (cleared first).
    pub(crate) fn encode(
        &mut self,
        buf: &mut Vec<u8>,
        model: &Model,
        x: &[nalgebra::Vector3<f64>],
        stamp: Timestamp,
    ) {
        buf.clear();
        for m in &self.meshes {
            let embedded;
            let points: &[nalgebra::Vector3<f64>] = match m.body.map(|k| &model.bodies()[k]) {
                None => x,
                Some(b) if b.embedding.is_some() => {
                    embedded = b.surface_vertices(x);
                    &embedded
                }
                Some(b) => {
                    self.scratch.clear();
                    self.scratch.extend(b.particles.iter().map(|&p| x[p as usize]));
                    &self.scratch
                }
            };
            self.head.clear();
            entity(stamp, m.id.clone()).encode(&mut self.head).expect("encoding into a Vec cannot fail");
            let primitive = m.before.len() + points_field_len(points) + m.after.len();
            let entity = self.head.len()
                + varint_len(len_key(m.entity_field))
                + varint_len(primitive as u64)
                + primitive;
            buf.reserve(entity + 16);
            put_len_field(buf, UPDATE_ENTITIES, entity);
            buf.extend_from_slice(&self.head);
            put_len_field(buf, m.entity_field, primitive);
            buf.extend_from_slice(&m.before);
            put_points(buf, m.points_field, points);
            buf.extend_from_slice(&m.after);
        }
        // the particles' spheres and the obstacles, which prost encodes as they are
        let mut entities = Vec::new();
        if let Some((diameter, colors)) = &self.particles {
            entities.push(particle_entity(stamp, x, *diameter, colors));
        }
        entities.extend(obstacle_entities(model, stamp));
        SceneUpdate { deletions: vec![], entities }.encode(buf).expect("encoding into a Vec cannot fail");
    }
}

/// A scene entity with no primitives yet.
fn entity(stamp: Timestamp, id: String) -> SceneEntity {
    SceneEntity {
        timestamp: Some(stamp),
        frame_id: "world".into(),
        id,
        frame_locked: true,
        ..Default::default()
    }
}

/// The obstacles' entities: spheres, planes as thin slabs whose top face is the plane, and the
/// static meshes as their triangles.
fn obstacle_entities(model: &Model, stamp: Timestamp) -> Vec<SceneEntity> {
    let mut entities = Vec::new();
    for (k, o) in model.obstacles().iter().enumerate() {
        let mut e = entity(stamp, format!("obstacle{k}"));
        match &o.shape {
            Shape::Sphere(s) => e.spheres.push(SpherePrimitive {
                pose: Some(Pose {
                    position: Some(Vector3 { x: s.center.x, y: s.center.y, z: s.center.z }),
                    orientation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }),
                }),
                size: Some(Vector3 { x: 2.0 * s.radius, y: 2.0 * s.radius, z: 2.0 * s.radius }),
                color: Some(OBSTACLE_GREY),
            }),
            Shape::Plane(p) => {
                // a thin slab whose top face is the plane: rotate +y onto the normal
                let q = nalgebra::UnitQuaternion::rotation_between(&nalgebra::Vector3::y(), &p.normal)
                    .unwrap_or_else(|| {
                        nalgebra::UnitQuaternion::from_axis_angle(
                            &nalgebra::Vector3::x_axis(),
                            std::f64::consts::PI,
                        )
                    });
                let c = p.point - p.normal * 0.005;
                e.cubes.push(CubePrimitive {
                    pose: Some(Pose {
                        position: Some(Vector3 { x: c.x, y: c.y, z: c.z }),
                        orientation: Some(Quaternion { x: q.i, y: q.j, z: q.k, w: q.w }),
                    }),
                    size: Some(Vector3 { x: 10.0, y: 0.01, z: 10.0 }),
                    color: Some(OBSTACLE_GREY),
                })
            }
        }
        entities.push(e);
    }
    for (k, m) in model.obstacle_meshes().iter().enumerate() {
        let mut e = entity(stamp, format!("obstacle_mesh{k}"));
        e.triangles.push(TriangleListPrimitive {
            pose: identity_pose(),
            points: m.surface.vertices.iter().map(point).collect(),
            color: Some(OBSTACLE_GREY),
            indices: m.surface.triangles.iter().flat_map(|t| t.iter().copied()).collect(),
            ..Default::default()
        });
        entities.push(e);
    }
    entities
}

/// The scene of one frame built as prost messages: what [`SceneEncoder`] must write.
#[cfg(test)]
pub(crate) fn scene_update(
    model: &Model,
    draw: &Draw,
    x: &[nalgebra::Vector3<f64>],
    stamp: Timestamp,
) -> SceneUpdate {
    let mut entities = Vec::new();
    let springs = line_springs(model, draw);
    if !springs.is_empty() {
        let mut e = entity(stamp, "springs".into());
        e.lines.push(LinePrimitive {
            points: x.iter().map(point).collect(),
            indices: springs.iter().flat_map(|&s| model.springs().ends[s as usize]).collect(),
            ..springs_line()
        });
        entities.push(e);
    }
    for (k, body) in model.bodies().iter().enumerate() {
        if !draw.surfaces || body.surface_triangles.is_empty() {
            continue;
        }
        let mut e = entity(stamp, format!("body{k}"));
        e.triangles.push(TriangleListPrimitive {
            points: body.surface_vertices(x).iter().map(point).collect(),
            indices: body.surface_triangles.iter().flat_map(|t| t.iter().copied()).collect(),
            ..body_triangles(k)
        });
        entities.push(e);
    }
    if draw.particles && !x.is_empty() {
        let (diameter, colors) = particle_style(model);
        entities.push(particle_entity(stamp, x, diameter, &colors));
    }
    entities.extend(obstacle_entities(model, stamp));
    SceneUpdate { deletions: vec![], entities }
}

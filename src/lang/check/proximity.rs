//! Proximity in the language: collision bodies (a robot link's `arm.link("name")`, obstacles
//! `sphere`, `box`, `cylinder`, `capsule`, `plane`, `mesh` with a frame as pose) and the
//! signed-distance expressions `distance(a, b)` and `self_distances(arm, activation)`, one
//! [`DistanceNode`] per pair.

use super::*;
use crate::expr::{Frame, Node};
use crate::geometry::{
    mesh, self_collision_pairs, Body, DistanceNode, GeometryError, Part, RangeSensorNode,
};
use crate::lang::resources::DataFile;
use nalgebra::{Isometry3, Vector3};
use std::sync::Arc;

/// The functions this file handles, with their signatures for diagnostics.
const FUNCTIONS: [(&str, &str); 9] = [
    ("sphere", "sphere(radius, pose)"),
    ("box", "box(size, pose)"),
    ("cylinder", "cylinder(radius, length, pose)"),
    ("capsule", "capsule(radius, length, pose)"),
    ("plane", "plane(pose)"),
    (
        "mesh",
        "mesh(\"file\", pose) or mesh(\"file\", pose, \"decompose\")",
    ),
    ("distance", "distance(a, b) or distance(a, b, activation)"),
    ("range_sensor", "range_sensor(frame, max_range, body, ...)"),
    (
        "self_distances",
        "self_distances(robot, activation) or self_distances(robot, activation, \"file.srdf\")",
    ),
];

/// A collision body of the task: its geometry and the frame it is attached to.
#[derive(Clone, Debug)]
pub(super) struct BodyRef {
    pub(super) body: Arc<Body>,
    pub(super) frame: Frame,
    /// Depends on no variable, input or time.
    pub(super) konst: bool,
}

impl Checker<'_> {
    /// Whether `name` is one of this file's functions.
    pub(super) fn is_proximity_function(name: &str) -> bool {
        FUNCTIONS.iter().any(|(n, _)| *n == name)
    }

    fn arity(&mut self, span: Span, name: &str, args: &[Expr], allowed: &[usize]) -> R<()> {
        if allowed.contains(&args.len()) {
            return Ok(());
        }
        let signature = FUNCTIONS
            .iter()
            .find(|(n, _)| *n == name)
            .map(|f| f.1)
            .unwrap_or(name);
        self.err(Diagnostic::new(
            Code::Arity,
            format!(
                "{name} takes {} arguments, found {}",
                allowed
                    .iter()
                    .map(|a| a.to_string())
                    .collect::<Vec<_>>()
                    .join(" or "),
                args.len()
            ),
            span,
            format!("expected {signature}"),
        ));
        Err(())
    }

    /// A constant positive length.
    fn length(&mut self, e: &Expr, what: &str) -> R<f64> {
        let tv = self.expect(e, Type::Scalar)?;
        let v = self
            .const_value(tv, e.span, what)?
            .as_scalar()
            .unwrap_or(f64::NAN);
        if !(v.is_finite() && v > 0.0) {
            self.err(Diagnostic::new(
                Code::BadValue,
                format!("{what} must be positive, got {v}"),
                e.span,
                "not a positive length",
            ));
            return Err(());
        }
        Ok(v)
    }

    fn push_body(&mut self, body: Body, frame: Frame, konst: bool) -> Val {
        self.bodies.push(BodyRef {
            body: Arc::new(body),
            frame,
            konst,
        });
        Val::Body(self.bodies.len() - 1)
    }

    fn body_arg(&mut self, e: &Expr) -> R<usize> {
        match self.eval(e)? {
            Val::Body(k) => Ok(k),
            Val::Poison => Err(()),
            other => {
                self.err(
                    Diagnostic::new(
                        Code::TypeMismatch,
                        format!("expected a collision body, found {}", other.describe()),
                        e.span,
                        format!("this is {}", other.describe()),
                    )
                    .with_help("a body is a robot link, arm.link(\"name\"), or an obstacle such as sphere(0.1, frame)"),
                );
                Err(())
            }
        }
    }

    fn geometry_error(&mut self, span: Span, e: GeometryError) {
        self.err(
            Diagnostic::new(Code::Resource, e.to_string(), span, "here")
                .with_note("mesh paths are relative to the URDF's (or task's) folder; `package://` paths are looked up in --package-path and ROS_PACKAGE_PATH"),
        );
    }

    /// Calls of the proximity functions.
    pub(super) fn proximity_call(&mut self, span: Span, func: &Ident, args: &[Expr]) -> R<Val> {
        let name = func.name.as_str();
        match name {
            "distance" => {
                self.arity(span, name, args, &[2, 3])?;
                let a = self.body_arg(&args[0]);
                let b = self.body_arg(&args[1]);
                let activation = match args.get(2) {
                    Some(e) => self.length(e, "the activation distance")?,
                    None => f64::INFINITY,
                };
                let (a, b) = (a?, b?);
                if self.bodies[a].body.is_unbounded() && self.bodies[b].body.is_unbounded() {
                    self.err(Diagnostic::new(
                        Code::TypeMismatch,
                        "the distance between two planes is not defined",
                        span,
                        "both bodies are planes",
                    ));
                    return Err(());
                }
                let d = self.distance_expr(a, b, activation);
                let konst = self.bodies[a].konst && self.bodies[b].konst;
                Ok(Val::Expr(Tv {
                    e: d.into(),
                    konst,
                    var: None,
                }))
            }
            "self_distances" => self.self_distances(span, args),
            "range_sensor" => self.range_sensor(span, args),
            "mesh" => {
                self.arity(span, name, args, &[2, 3])?;
                let decompose = match args.get(2).map(|a| &a.kind) {
                    None => false,
                    Some(ExprKind::Str(s)) if s == "decompose" => true,
                    Some(_) => {
                        self.err(
                            Diagnostic::new(
                                Code::TypeMismatch,
                                "the third argument of mesh is \"decompose\"",
                                args[2].span,
                                "not \"decompose\"",
                            )
                            .with_help("leave it out for the convex hull, or write \"decompose\" for convex parts"),
                        );
                        return Err(());
                    }
                };
                let ExprKind::Str(file) = &args[0].kind else {
                    self.err(Diagnostic::new(
                        Code::TypeMismatch,
                        "expected a quoted mesh file name",
                        args[0].span,
                        "not a string",
                    ));
                    return Err(());
                };
                let pose = self.expect(&args[1], Type::Frame)?;
                let found = self
                    .resources
                    .mesh(file, None)
                    .map_err(|tried| GeometryError::MeshNotFound {
                        what: "obstacle".into(),
                        filename: file.clone(),
                        tried,
                    })
                    .and_then(|source| {
                        let shown = source.shown();
                        let (pts, tris) = mesh::load_source_triangles(&source, None)?;
                        if decompose {
                            Part::convex_decomposition(Isometry3::identity(), &pts, &tris, &shown)
                        } else {
                            Part::convex_hull(Isometry3::identity(), &pts, &shown)
                        }
                    });
                match found {
                    Ok(part) => {
                        let AnyExpr::Frame(f) = pose.e else {
                            return Err(());
                        };
                        Ok(self.push_body(Body::new(file.clone(), vec![part]), f, pose.konst))
                    }
                    Err(e) => {
                        self.geometry_error(args[0].span, e);
                        Err(())
                    }
                }
            }
            _ => {
                let sizes = match name {
                    "plane" => 0,
                    "sphere" | "box" => 1,
                    _ => 2,
                };
                self.arity(span, name, args, &[sizes + 1])?;
                let part = match name {
                    "plane" => Ok(Part::plane(Isometry3::identity())),
                    "sphere" => {
                        Part::sphere(Isometry3::identity(), self.length(&args[0], "the radius")?)
                    }
                    "box" => {
                        let tv = self.expect(&args[0], Type::Vector)?;
                        let v = self.const_value(tv, args[0].span, "the box size")?;
                        let size = match v {
                            Value::Vector(s) => s,
                            _ => Vector3::zeros(),
                        };
                        Part::cuboid(Isometry3::identity(), size)
                    }
                    _ => {
                        let r = self.length(&args[0], "the radius");
                        let l = self.length(&args[1], "the length");
                        let (r, l) = (r?, l?);
                        if name == "cylinder" {
                            Part::cylinder(Isometry3::identity(), r, l)
                        } else {
                            Part::capsule(Isometry3::identity(), r, l)
                        }
                    }
                };
                let pose = self.expect(&args[sizes], Type::Frame)?;
                match part {
                    Ok(part) => {
                        let AnyExpr::Frame(f) = pose.e else {
                            return Err(());
                        };
                        Ok(self.push_body(Body::new(name, vec![part]), f, pose.konst))
                    }
                    Err(e) => {
                        self.err(Diagnostic::new(
                            Code::BadValue,
                            e.to_string(),
                            args[0].span,
                            "not a valid size",
                        ));
                        Err(())
                    }
                }
            }
        }
    }

    /// `range_sensor(frame, max_range, body, ...)`: the range along the frame's z axis to the
    /// first body hit, or `max_range`.
    fn range_sensor(&mut self, span: Span, args: &[Expr]) -> R<Val> {
        if args.len() < 3 {
            self.err(Diagnostic::new(
                Code::Arity,
                format!("range_sensor takes a frame, a maximum range and at least one body, found {} arguments", args.len()),
                span,
                "expected range_sensor(frame, max_range, body, ...)",
            ));
            return Err(());
        }
        let sensor = self.expect(&args[0], Type::Frame);
        let max_range = self.length(&args[1], "the maximum range");
        let mut bodies = Vec::new();
        let mut failed = false;
        for a in &args[2..] {
            match self.body_arg(a) {
                Ok(k) => bodies.push(k),
                Err(()) => failed = true,
            }
        }
        let (sensor, max_range) = (sensor?, max_range?);
        if failed {
            return Err(());
        }
        let AnyExpr::Frame(sf) = sensor.e else {
            return Err(());
        };
        let node: Arc<dyn Node> = Arc::new(RangeSensorNode::new(
            max_range,
            bodies
                .iter()
                .map(|&k| self.bodies[k].body.clone())
                .collect(),
        ));
        let mut frames: Vec<AnyExpr> = vec![sf.into()];
        frames.extend(bodies.iter().map(|&k| AnyExpr::from(self.bodies[k].frame)));
        let konst = sensor.konst && bodies.iter().all(|&k| self.bodies[k].konst);
        match self.b.graph.node(node, &frames) {
            Ok(out) => Ok(Val::Expr(Tv {
                e: out[0],
                konst,
                var: None,
            })),
            Err(e) => unreachable!("the range sensor takes frames: {e}"),
        }
    }

    /// One distance node between bodies `a` and `b`.
    fn distance_expr(&mut self, a: usize, b: usize, activation: f64) -> Scalar {
        let (ba, bb) = (&self.bodies[a], &self.bodies[b]);
        let node: Arc<dyn Node> = Arc::new(DistanceNode::new(
            ba.body.clone(),
            bb.body.clone(),
            activation,
        ));
        let (fa, fb) = (ba.frame, bb.frame);
        match self.b.graph.node(node, &[fa.into(), fb.into()]) {
            Ok(out) => out[0]
                .as_scalar()
                .expect("the distance node has one scalar output"),
            Err(e) => unreachable!("the distance node takes two frames: {e}"),
        }
    }

    /// `arm.link("name")`: the link's collision geometry at its frame; with `decompose`
    /// (`arm.link("name", "decompose")`) its meshes split into convex parts.
    pub(super) fn link_body(
        &mut self,
        which: usize,
        link: &str,
        span: Span,
        decompose: bool,
    ) -> R<Val> {
        let robot = self.b.robots.get(which).ok_or(())?;
        let model = robot.binding.model();
        let Some(index) = model.link_index(link) else {
            self.unknown_link(which, link, span, "link");
            return Err(());
        };
        if let Some(&k) = self.link_bodies.get(&(which, index, decompose)) {
            return Ok(Val::Body(k));
        }
        let resources = self.resources;
        let built = Body::from_link_sources(model, index, decompose, &|filename| {
            resources.mesh(filename, Some(&robot.path))
        });
        let frame = robot.binding.link_frame(link).ok_or(())?;
        let path = robot.path.clone();
        match built {
            Ok(body) if body.has_geometry() => {
                let v = self.push_body(body, frame, false);
                if let Val::Body(k) = v {
                    self.link_bodies.insert((which, index, decompose), k);
                }
                Ok(v)
            }
            Ok(_) => {
                self.err(
                    Diagnostic::new(Code::Resource, format!("link '{link}' of {path} has no collision geometry"), span, "no <collision> in this link")
                        .with_help("add a <collision> element (a primitive shape or a mesh) to the link in the URDF"),
                );
                Err(())
            }
            Err(e) => {
                self.geometry_error(span, e);
                Err(())
            }
        }
    }

    /// `self_distances(arm, activation [, "file.srdf"])`: the distance of every link pair
    /// that may collide (adjacent links and the SRDF's `<disable_collisions>` excluded), as
    /// an array, one row each.
    fn self_distances(&mut self, span: Span, args: &[Expr]) -> R<Val> {
        self.arity(span, "self_distances", args, &[2, 3])?;
        let which = match self.eval(&args[0])? {
            Val::Robot(k) => k,
            Val::Poison => return Err(()),
            other => {
                self.err(Diagnostic::new(
                    Code::TypeMismatch,
                    format!("expected a robot, found {}", other.describe()),
                    args[0].span,
                    format!("this is {}", other.describe()),
                ));
                return Err(());
            }
        };
        let activation = self.length(&args[1], "the activation distance")?;
        let srdf = match args.get(2) {
            None => None,
            Some(e) => {
                let ExprKind::Str(file) = &e.kind else {
                    self.err(Diagnostic::new(
                        Code::TypeMismatch,
                        "expected a quoted SRDF file name",
                        e.span,
                        "not a string",
                    ));
                    return Err(());
                };
                match self.resources.text(file, DataFile::Srdf) {
                    Ok(text) => Some((text, file.clone(), e.span)),
                    Err(err) => {
                        self.err(
                            Diagnostic::new(
                                Code::Resource,
                                format!("cannot read SRDF '{file}'"),
                                e.span,
                                err.to_string(),
                            )
                            .with_note(self.resources.path_note()),
                        );
                        return Err(());
                    }
                }
            }
        };
        let robot = self.b.robots.get(which).ok_or(())?;
        let pairs = match self_collision_pairs(
            robot.binding.model(),
            srdf.as_ref().map(|(t, n, _)| (t.as_str(), n.as_str())),
        ) {
            Ok(p) => p,
            Err(e) => {
                let at = srdf.as_ref().map(|s| s.2).unwrap_or(span);
                self.err(Diagnostic::new(
                    Code::Resource,
                    "invalid SRDF",
                    at,
                    e.to_string(),
                ));
                return Err(());
            }
        };
        let names: Vec<(String, String)> = pairs
            .iter()
            .map(|&(a, b)| {
                let l = robot.binding.model().links();
                (l[a].name.clone(), l[b].name.clone())
            })
            .collect();
        let mut items = Vec::with_capacity(names.len());
        for (a, b) in names {
            let (Val::Body(ka), Val::Body(kb)) = (
                self.link_body(which, &a, span, false)?,
                self.link_body(which, &b, span, false)?,
            ) else {
                return Err(());
            };
            let d = self.distance_expr(ka, kb, activation);
            items.push(Tv {
                e: d.into(),
                konst: false,
                var: None,
            });
        }
        Ok(Val::Array(items))
    }
}

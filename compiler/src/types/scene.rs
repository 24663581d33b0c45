//! The scene: objects (their kind, pose and attributes) and features,
//! checked and lowered.

use super::*;

impl Checker<'_> {
    pub(super) fn scene(&mut self, scenes: &[&ast::Scene], out: &mut ir::Program) {
        let mut seen: BTreeMap<String, Span> = BTreeMap::new();
        if let [_, second, ..] = scenes {
            self.find(TypeFinding::SecondScene {
                span: second.span,
                first: scenes.first().map_or(second.span, |s| s.span),
            });
        }
        let Some(scene) = scenes.first() else { return };
        out.name = scene.name.as_ref().map(|n| n.value.clone());
        for e in &scene.entries {
            match e {
                ast::SceneEntry::Frame(f) => {
                    if f.name != "robot" {
                        self.find(TypeFinding::UnknownFrame {
                            span: f.span,
                            name: f.name.clone(),
                        });
                    }
                }
                ast::SceneEntry::Workspace { min, max, span } => {
                    let lo = [min[0].value, min[1].value, min[2].value];
                    let hi = [max[0].value, max[1].value, max[2].value];
                    // Each corner is a length on a table (an error said
                    // where, if not).
                    let in_range = self.within_metres(min, "the workspace")
                        && self.within_metres(max, "the workspace");
                    if !in_range {
                        // Already reported.
                    } else if lo.iter().zip(&hi).any(|(a, b)| a >= b) {
                        self.find(TypeFinding::EmptyWorkspace { span: *span });
                    } else {
                        out.workspace = Some((lo, hi));
                    }
                }
                ast::SceneEntry::Object(o) => {
                    let Some(key) = self.claim(&mut seen, &o.name, Entry::Object) else {
                        continue;
                    };
                    let obj = self.object(o, key);
                    out.objects.push(obj);
                }
                ast::SceneEntry::Feature(f) => {
                    let Some(key) = self.claim(&mut seen, &f.name, Entry::Feature) else {
                        continue;
                    };
                    if let Some(feature) = self.feature(f, key) {
                        out.features.push(feature);
                    }
                }
            }
        }
    }

    /// The key of a scene entry's name, recorded in `seen`; `None`, with a
    /// diagnostic, when the name is empty or already taken.
    pub(super) fn claim(
        &mut self,
        seen: &mut BTreeMap<String, Span>,
        name: &ast::Name,
        entry: Entry,
    ) -> Option<String> {
        let key = name.key();
        if key.is_empty() {
            self.find(TypeFinding::EmptyName {
                span: name.span,
                entry,
            });
            return None;
        }
        if let Some(first) = seen.get(&key) {
            self.find(TypeFinding::DeclaredTwice {
                span: name.span,
                first: *first,
                entry,
                name: name.value.clone(),
            });
            return None;
        }
        seen.insert(key.clone(), name.span);
        Some(key)
    }

    /// One object: its kind's defaults, its attributes, the checks of its
    /// size and state, then the pose the world gives it.
    pub(super) fn object(&mut self, o: &ast::ObjectDecl, key: String) -> ir::Object {
        let env = self.env;
        let kind_ok = env.kinds.contains_key(&o.kind.name);
        if !kind_ok {
            self.find(TypeFinding::UnknownObjectKind {
                span: o.kind.span,
                kind: o.kind.name.clone(),
                close: did_you_mean(&o.kind.name, env.kinds.keys().map(String::as_str)),
                no_kinds: env.kinds.is_empty(),
            });
        }
        let chain = env.kind_chain(&o.kind.name);
        let mut obj = ir::Object {
            name: o.name.value.clone(),
            key,
            kind: o.kind.name.clone(),
            kinds: chain.iter().map(|k| k.name.clone()).collect(),
            size: chain.iter().find_map(|k| k.size).unwrap_or([0.05; 3]),
            interior: chain.iter().find_map(|k| k.interior),
            mass: chain.iter().find_map(|k| k.mass).unwrap_or(0.1),
            flags: chain.iter().flat_map(|k| k.flags.iter().cloned()).collect(),
            color: None,
            at: None,
            closed: false,
            state: BTreeSet::new(),
            span: o.name.span,
        };
        let has_size = chain.iter().any(|k| k.size.is_some());
        let written = self.attributes(o, &mut obj, kind_ok);
        if kind_ok && !has_size && !written.size {
            self.find(TypeFinding::NoSize {
                span: o.name.span,
                object: o.name.value.clone(),
                kind: o.kind.name.clone(),
            });
        }
        if let Some(inner) = obj.interior {
            if inner.iter().zip(obj.size).any(|(i, s)| *i > s) {
                self.find(TypeFinding::InteriorTooLarge {
                    span: o.name.span,
                    object: o.name.value.clone(),
                    interior: inner,
                    size: obj.size,
                });
            }
        }
        if obj.flags.contains("openable") && written.state.is_none() {
            obj.closed = true;
        }
        self.world_pose(&chain, &mut obj, written.at);
        obj
    }

    /// An object's attributes read into `obj` (those that do not apply
    /// reported), one arm per attribute; what was written.
    fn attributes(&mut self, o: &ast::ObjectDecl, obj: &mut ir::Object, kind_ok: bool) -> Written {
        let env = self.env;
        let mut written = Written::default();
        let mut builder = EnvBuilder::new();
        for a in &o.attrs {
            match (a.name.name.as_str(), &a.value) {
                ("at", Some(v)) => {
                    written.at = Some(v.span());
                    obj.at = builder.vec3(v, "at", false);
                }
                ("size", Some(v)) => {
                    written.size = true;
                    if let Some(s) = builder.vec3(v, "size", true) {
                        obj.size = s;
                    }
                }
                ("interior", Some(v)) => obj.interior = builder.vec3(v, "interior", true),
                ("color", Some(Value::Name(n))) => obj.color = Some(n.value.clone()),
                ("mass", Some(Value::Number(n))) if n.value > 0.0 => obj.mass = n.value,
                (s @ ("open" | "closed"), None) => {
                    if let Some(first) = written.state {
                        self.find(TypeFinding::StateTwice {
                            span: a.span,
                            first,
                        });
                    } else if kind_ok && !obj.flags.contains("openable") {
                        self.find(TypeFinding::NotOpenable {
                            span: a.span,
                            object: o.name.value.clone(),
                            state: s.to_string(),
                            kind: o.kind.name.clone(),
                        });
                    }
                    written.state = Some(a.span);
                    obj.closed = s == "closed";
                }
                (flag, None) if env.is_flag(flag) => {
                    obj.flags.insert(flag.to_string());
                }
                // A unary state predicate true of the object at the start.
                (fact, None)
                    if crate::ir::effects::is_state_predicate(env, fact)
                        && env
                            .predicates
                            .get(fact)
                            .is_some_and(|p| p.params.len() == 1) =>
                {
                    obj.state.insert(fact.to_string());
                }
                (name @ ("at" | "size" | "interior" | "color" | "mass"), _) => {
                    self.find(TypeFinding::AttributeValue {
                        span: a.value.as_ref().map_or(a.span, Value::span),
                        attribute: name.to_string(),
                    });
                }
                (other, _) => self.unknown_attribute(a, other),
            }
        }
        self.diagnostics.extend(builder.diagnostics);
        written
    }

    /// Report the attribute `a` (named `other`), which no object has, with
    /// the closest that they have.
    fn unknown_attribute(&mut self, a: &ast::Attr, other: &str) {
        let env = self.env;
        let known = ["at", "size", "interior", "color", "mass", "open", "closed"];
        let mut cands: Vec<&str> = known.to_vec();
        cands.extend(env.flags());
        cands.extend(
            env.predicates
                .values()
                .filter(|p| {
                    p.params.len() == 1 && crate::ir::effects::is_state_predicate(env, &p.name)
                })
                .map(|p| p.name.as_str()),
        );
        self.find(TypeFinding::UnknownObjectAttribute {
            span: a.name.span,
            name: other.to_string(),
            close: did_you_mean(other, cands),
        });
    }

    /// The kind's conventions for `at` (`origin: bottom`) and the poses the
    /// world fixes (`fixed_at`, `fixed_z`): `obj.at` becomes the centre of
    /// the bounding box, as everywhere after the checker.
    pub(super) fn world_pose(
        &mut self,
        chain: &[&KindInfo],
        obj: &mut ir::Object,
        at_span: Option<Span>,
    ) {
        let fixed_at = chain.iter().find_map(|k| k.fixed_at);
        let fixed_z = chain.iter().find_map(|k| k.fixed_z);
        let bottom = chain.iter().find_map(|k| k.origin_bottom).unwrap_or(false);
        let mut overridden = None;
        // LongVIL's spawner writes z = 0.03 for every object, the loader
        // then pins a box to the table and a drawer to its pose: a written
        // height up to that drop is the convention, not a contradiction.
        const SPAWN_DROP: f64 = 0.03 + 1e-9;
        if let Some(f) = fixed_at {
            if obj.at.is_some_and(|a| {
                (a[0] - f[0]).abs() > 1e-9
                    || (a[1] - f[1]).abs() > 1e-9
                    || (a[2] - f[2]).abs() > SPAWN_DROP
            }) {
                overridden = Some(WorldPose::At(f));
            }
            obj.at = Some(f);
        } else if let (Some(z), Some(at)) = (fixed_z, obj.at.as_mut()) {
            if (at[2] - z).abs() > SPAWN_DROP {
                overridden = Some(WorldPose::Z { z, written: at[2] });
            }
            at[2] = z;
        }
        if let (Some(pose), Some(span)) = (overridden, at_span) {
            self.find(TypeFinding::PositionSet {
                span,
                kind: obj.kind.clone(),
                pose,
            });
        }
        if bottom {
            if let Some(at) = obj.at.as_mut() {
                at[2] += obj.size[2] / 2.0;
            }
        }
    }

    /// A feature of the scene, or None after reporting what is wrong with
    /// it: it takes `color: name` and `path: [(x, y, z), (x, y, z), …]`
    /// (two or more points), nothing else.
    pub(super) fn feature(&mut self, f: &ast::FeatureDecl, key: String) -> Option<ir::Feature> {
        let mut color = None;
        let mut path: Option<(Vec<[f64; 3]>, Vec<Span>)> = None;
        let mut path_span: Option<Span> = None;
        let mut ok = true;
        for a in &f.attrs {
            match (a.name.name.as_str(), &a.value) {
                ("color", Some(Value::Name(n))) => color = Some(n.value.clone()),
                ("path", Some(v)) => {
                    if let Some(first) = path_span {
                        self.find(TypeFinding::PathTwice {
                            span: a.span,
                            first,
                        });
                        ok = false;
                        continue;
                    }
                    path_span = Some(a.span);
                    path = self.feature_path(v);
                    ok &= path.is_some();
                }
                (name @ ("color" | "path"), _) => {
                    self.find(TypeFinding::AttributeValue {
                        span: a.value.as_ref().map_or(a.span, Value::span),
                        attribute: name.to_string(),
                    });
                    ok = false;
                }
                (other, _) => {
                    self.find(TypeFinding::UnknownFeatureAttribute {
                        span: a.name.span,
                        name: other.to_string(),
                        close: did_you_mean(other, ["color", "path"]),
                    });
                    ok = false;
                }
            }
        }
        if path_span.is_none() {
            self.find(TypeFinding::NoPath {
                span: f.name.span,
                feature: f.name.value.clone(),
            });
            ok = false;
        }
        let (path, point_spans) = path?;
        ok.then(|| ir::Feature {
            name: f.name.value.clone(),
            key,
            color,
            path,
            span: f.name.span,
            point_spans,
        })
    }

    /// The points of a feature's `path:`: a list of two or more 3-vectors.
    /// Whether every number is a length on a table (finite, at most
    /// [`MAX_METRES`](crate::resolve::MAX_METRES)); an error at the first
    /// that is not.
    pub(super) fn within_metres(&mut self, ns: &[ast::Number], what: &str) -> bool {
        match crate::resolve::beyond_metres(ns, what) {
            None => true,
            Some(d) => {
                self.push(d);
                false
            }
        }
    }

    pub(super) fn feature_path(&mut self, v: &Value) -> Option<(Vec<[f64; 3]>, Vec<Span>)> {
        let Value::List(items, span) = v else {
            self.find(TypeFinding::PathNotList { span: v.span() });
            return None;
        };
        let mut points = Vec::new();
        let mut spans = Vec::new();
        let mut ok = true;
        for item in items {
            match item {
                Value::Vector(ns, s) if ns.len() == 3 => {
                    if !self.within_metres(ns, "a point of a path") {
                        ok = false;
                        continue;
                    }
                    points.push([
                        ns.first().map_or(0.0, |n| n.value),
                        ns.get(1).map_or(0.0, |n| n.value),
                        ns.get(2).map_or(0.0, |n| n.value),
                    ]);
                    spans.push(*s);
                }
                other => {
                    self.find(TypeFinding::PointNotTriple { span: other.span() });
                    ok = false;
                }
            }
        }
        if ok && points.len() < 2 {
            self.find(TypeFinding::PathTooShort {
                span: *span,
                points: points.len(),
            });
            ok = false;
        }
        ok.then_some((points, spans))
    }

    pub(super) fn find_feature(&self, out: &ir::Program, value: &str) -> Option<FeatureId> {
        let key = name_key(value);
        out.features
            .iter()
            .position(|f| f.key == key)
            .map(FeatureId)
    }

    pub(super) fn unknown_feature(&mut self, out: &ir::Program, value: &str, span: Span) {
        let cands: Vec<&str> = out.features.iter().map(|f| f.name.as_str()).collect();
        self.find(TypeFinding::Unknown {
            span,
            what: Unknown::Feature,
            name: value.to_string(),
            close: did_you_mean(value, cands.iter().copied()),
            candidates: cands.iter().map(|c| c.to_string()).collect(),
        });
    }

    pub(super) fn find_object(&self, out: &ir::Program, value: &str) -> Option<ObjectId> {
        let key = name_key(value);
        out.objects.iter().position(|o| o.key == key).map(ObjectId)
    }

    pub(super) fn unknown_object(&mut self, out: &ir::Program, value: &str, span: Span) {
        let cands: Vec<&str> = out.objects.iter().map(|o| o.name.as_str()).collect();
        let keys: Vec<&str> = out.objects.iter().map(|o| o.key.as_str()).collect();
        self.find(TypeFinding::Unknown {
            span,
            what: Unknown::Object,
            name: value.to_string(),
            close: did_you_mean(value, cands.iter().copied())
                .or_else(|| did_you_mean(&name_key(value), keys)),
            candidates: cands.iter().map(|c| c.to_string()).collect(),
        });
    }

    pub(super) fn relation_arg(&mut self, value: &str, span: Span) -> Option<String> {
        match self.env.relation_key(value) {
            Some(k) => Some(k.to_string()),
            None => {
                let names: Vec<&str> = self.env.relation_names.keys().map(String::as_str).collect();
                self.find(TypeFinding::Unknown {
                    span,
                    what: Unknown::Relation,
                    name: value.to_string(),
                    close: did_you_mean(value, names.iter().copied()),
                    candidates: names.iter().map(|n| n.to_string()).collect(),
                });
                None
            }
        }
    }

    pub(super) fn check_kind(&mut self, out: &ir::Program, id: ObjectId, want: &Ty, span: Span) {
        if let (Ty::Object(Some(k)), Some(o)) = (want, out.object(id)) {
            if !self.env.kind_is(&o.kind, k) {
                self.find(TypeFinding::WrongKind {
                    span,
                    want: k.clone(),
                    object: o.name.clone(),
                    kind: o.kind.clone(),
                });
            }
        }
    }
}

/// What an object's attributes said beyond their values: whether `size` was
/// written, and where `open` or `closed` and `at` were.
#[derive(Default)]
struct Written {
    size: bool,
    state: Option<Span>,
    at: Option<Span>,
}

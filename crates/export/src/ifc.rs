//! IFC 4 export: the layout as a BIM model (ISO 10303-21 text, schema `IFC4`).
//!
//! Spatial structure `IfcProject → IfcSite → IfcBuilding → IfcBuildingStorey`,
//! all placed at the site origin (scan2twin's site frame: metres inside, z up,
//! x and y as in `layout.json`), so an element's `IfcLocalPlacement` is its
//! `world_from_model`. Each facility is an `IfcBuildingElementProxy`, or the
//! class its model's `ifc_class` attribute names (see [`super::ifc_class::CLASSES`]), contained in
//! the storey, with
//! - its library model as a type (`IfcBuildingElementProxyType` or the class's
//!   type) shared by every facility of that model, holding the model's mesh once
//!   as an `IfcRepresentationMap` of an `IfcTriangulatedFaceSet` (decimated above
//!   `[export] ifc_max_triangles`, `ifc_body`), which each facility maps;
//! - without a mesh (a dummy, a point-cloud model, a model not in the library):
//!   its own box of footprint and height;
//! - the property set `Pset_Scan2twin`: facility id, model, status, fit figures,
//!   scan id and time, confirmed.
//!
//! Lengths are in `[export] ifc_unit` (millimetres unless set to metres); angles
//! are directions. GlobalIds derive from the facility id and the model name, so
//! they stay the same across exports. Written with [`super::ifc_step`]; checked
//! by IfcOpenShell in the tests.

use std::collections::BTreeMap;

use super::ifc_body::{box_body, mesh_body, Body};
use super::ifc_class::{class_of, pset_values, IfcClass};
use super::ifc_step::{guid, list, opt_string, real, real_fixed, string, triple, Ref, Step};
use super::plan::{extent_rect, Facility};
use super::{Error, ExportFile, ExportSettings, Prepared};
use scan2twin_geom::layout::{Status, DUMMY_MODEL};

/// The IFC file of a prepared layout.
pub fn write(
    prepared: &Prepared<'_>,
    stem: &str,
    settings: &ExportSettings,
) -> Result<ExportFile, Error> {
    let mut w = Writer::new(settings);
    let storey = w.spatial(prepared);
    let types = w.types(prepared);
    let mut elements = Vec::new();
    let mut typed: BTreeMap<&str, Vec<Ref>> = BTreeMap::new();
    for f in &prepared.resolved.facilities {
        let key = type_key(f);
        let t = &types[key];
        let e = w.element(prepared, f, storey.placement, t);
        w.pset(prepared, f, e);
        typed.entry(key).or_default().push(e);
        elements.push(e);
    }
    if !elements.is_empty() {
        let args = format!(
            "{},$,$,$,{},{}",
            w.id("contains"),
            list(&elements),
            storey.storey
        );
        w.step.add("IfcRelContainedInSpatialStructure", &args);
    }
    for (key, objects) in &typed {
        let args = format!(
            "{},$,$,$,{},{}",
            w.id(&format!("typed:{key}")),
            list(objects),
            types[*key].entity
        );
        w.step.add("IfcRelDefinesByType", &args);
    }
    let time = prepared
        .layout
        .scan
        .time
        .clone()
        .unwrap_or_else(|| "2000-01-01T00:00:00".into());
    let name = format!("{stem}.ifc");
    let text = w
        .step
        .finish(&name, &time, "ViewDefinition [ReferenceView_V1.2]");
    Ok(ExportFile {
        name,
        media_type: "application/x-step",
        bytes: text.into_bytes(),
    })
}

/// The type a facility is typed by: its model's, or the dummies' one.
fn type_key(f: &Facility) -> &str {
    if f.placement.status == Status::Dummy {
        DUMMY_MODEL
    } else {
        &f.placement.model
    }
}

/// A written type: its entity, its class and its shared body (if any).
struct TypeRef {
    entity: Ref,
    class: &'static IfcClass,
    map: Option<Ref>,
}

struct Storey {
    storey: Ref,
    placement: Ref,
}

/// The file being written and the instances everything shares.
struct Writer {
    step: Step,
    /// File units per metre.
    scale: f64,
    max_triangles: usize,
    /// The identity `IfcAxis2Placement3D`.
    wcs: Ref,
    body_context: Ref,
    /// The identity `IfcCartesianTransformationOperator3D` of mapped items.
    identity_op: Ref,
    units: Ref,
    context: Ref,
}

impl Writer {
    fn new(settings: &ExportSettings) -> Writer {
        let mut step = Step::default();
        let scale = settings.ifc_unit.per_m();
        let prefix = if scale == 1000.0 { ".MILLI." } else { "$" };
        let length = step.add("IfcSIUnit", &format!("*,.LENGTHUNIT.,{prefix},.METRE."));
        let angle = step.add("IfcSIUnit", "*,.PLANEANGLEUNIT.,$,.RADIAN.");
        let units = step.add("IfcUnitAssignment", &list([length, angle]));
        let origin = step.add("IfcCartesianPoint", "(0.,0.,0.)");
        let z_axis = step.add("IfcDirection", "(0.,0.,1.)");
        let x_axis = step.add("IfcDirection", "(1.,0.,0.)");
        let wcs = step.add(
            "IfcAxis2Placement3D",
            &format!("{origin},{z_axis},{x_axis}"),
        );
        let north = step.add("IfcDirection", "(0.,1.)");
        let context = step.add(
            "IfcGeometricRepresentationContext",
            &format!("$,'Model',3,{},{wcs},{north}", real(1e-5 * scale)),
        );
        let body_context = step.add(
            "IfcGeometricRepresentationSubContext",
            &format!("'Body','Model',*,*,*,*,{context},$,.MODEL_VIEW.,$"),
        );
        let identity_op = step.add(
            "IfcCartesianTransformationOperator3D",
            &format!("$,$,{origin},$,$"),
        );
        Writer {
            step,
            scale,
            max_triangles: settings.ifc_max_triangles,
            wcs,
            body_context,
            identity_op,
            units,
            context,
        }
    }

    fn id(&self, role: &str) -> String {
        string(&guid(&format!("scan2twin:{role}")))
    }

    /// Project, site, building and storey, aggregated in that order.
    fn spatial(&mut self, prepared: &Prepared<'_>) -> Storey {
        let name = match prepared.layout.scan.file.as_str() {
            "" => "scan2twin layout".to_string(),
            f => format!("scan2twin layout of {f}"),
        };
        let project = self.step.add(
            "IfcProject",
            &format!(
                "{},$,{},$,$,$,$,({}),{}",
                self.id("project"),
                string(&name),
                self.context,
                self.units
            ),
        );
        let site_at = self
            .step
            .add("IfcLocalPlacement", &format!("$,{}", self.wcs));
        let site = self.step.add(
            "IfcSite",
            &format!(
                "{},$,'Site',$,$,{site_at},$,$,.ELEMENT.,$,$,$,$,$",
                self.id("site")
            ),
        );
        let building_at = self
            .step
            .add("IfcLocalPlacement", &format!("{site_at},{}", self.wcs));
        let building = self.step.add(
            "IfcBuilding",
            &format!(
                "{},$,'Hall',$,$,{building_at},$,$,.ELEMENT.,$,$,$",
                self.id("building")
            ),
        );
        let storey_at = self
            .step
            .add("IfcLocalPlacement", &format!("{building_at},{}", self.wcs));
        let elevation = real(prepared.floor.floor_z_m * self.scale);
        let storey = self.step.add(
            "IfcBuildingStorey",
            &format!(
                "{},$,'Floor',$,$,{storey_at},$,$,.ELEMENT.,{elevation}",
                self.id("storey")
            ),
        );
        for (role, whole, part) in [
            ("site", project, site),
            ("building", site, building),
            ("storey", building, storey),
        ] {
            let args = format!(
                "{},$,$,$,{whole},({part})",
                self.id(&format!("aggregates:{role}"))
            );
            self.step.add("IfcRelAggregates", &args);
        }
        Storey {
            storey,
            placement: storey_at,
        }
    }

    /// One type per model the layout uses (by name), with its shared body.
    fn types(&mut self, prepared: &Prepared<'_>) -> BTreeMap<String, TypeRef> {
        let mut out = BTreeMap::new();
        for f in &prepared.resolved.facilities {
            let key = type_key(f);
            if out.contains_key(key) {
                continue;
            }
            let model = prepared
                .resolved
                .models
                .get(key)
                .filter(|_| f.placement.status != Status::Dummy);
            let class = class_of(model);
            let body = model
                .and_then(|m| m.mesh.as_ref())
                .and_then(|m| mesh_body(m, self.max_triangles));
            let map = body.map(|b| {
                let shape = self.shape(&b);
                self.step
                    .add("IfcRepresentationMap", &format!("{},{shape}", self.wcs))
            });
            let maps = map.map(|m| format!("({m})")).unwrap_or_else(|| "$".into());
            let args = format!(
                "{},$,{},$,$,$,{maps},$,{}",
                self.id(&format!("type:{key}")),
                string(key),
                class.type_tail
            );
            let entity = self.step.add(class.type_entity, &args);
            out.insert(key.to_string(), TypeRef { entity, class, map });
        }
        out
    }

    /// `IfcShapeRepresentation` 'Body' of a triangulated face set.
    fn shape(&mut self, body: &Body) -> Ref {
        let decimals = if self.scale >= 1000.0 { 4 } else { 7 };
        let points = list(
            body.vertices
                .iter()
                .map(|v| list(v.iter().map(|c| real_fixed(c * self.scale, decimals)))),
        );
        let coords = self.step.add("IfcCartesianPointList3D", &points);
        let index = list(body.triangles.iter().map(|t| list(t.iter().map(|i| i + 1))));
        let faces = self
            .step
            .add("IfcTriangulatedFaceSet", &format!("{coords},$,$,{index},$"));
        self.step.add(
            "IfcShapeRepresentation",
            &format!("{},'Body','Tessellation',({faces})", self.body_context),
        )
    }

    /// The element of a facility: placement, body, class; returns it.
    fn element(
        &mut self,
        prepared: &Prepared<'_>,
        f: &Facility,
        storey_at: Ref,
        t: &TypeRef,
    ) -> Ref {
        let p = &f.placement;
        let rows = f.pose.to_rows();
        let location = self.step.add(
            "IfcCartesianPoint",
            &triple([0, 1, 2].map(|r| rows[r][3] * self.scale)),
        );
        let axis = self.step.add(
            "IfcDirection",
            &triple([rows[0][2], rows[1][2], rows[2][2]]),
        );
        let ref_dir = self.step.add(
            "IfcDirection",
            &triple([rows[0][0], rows[1][0], rows[2][0]]),
        );
        let frame = self.step.add(
            "IfcAxis2Placement3D",
            &format!("{location},{axis},{ref_dir}"),
        );
        let placement = self
            .step
            .add("IfcLocalPlacement", &format!("{storey_at},{frame}"));
        let representation = match t.map {
            Some(map) => {
                let item = self
                    .step
                    .add("IfcMappedItem", &format!("{map},{}", self.identity_op));
                self.step.add(
                    "IfcShapeRepresentation",
                    &format!(
                        "{},'Body','MappedRepresentation',({item})",
                        self.body_context
                    ),
                )
            }
            None => {
                let body = self.facility_box(prepared, f);
                self.shape(&body)
            }
        };
        let product = self.step.add(
            "IfcProductDefinitionShape",
            &format!("$,$,({representation})"),
        );
        let tail = if t.class.predefined { ",$" } else { "" };
        let args = format!(
            "{},$,{},{},{},{placement},{product},{}{tail}",
            self.id(&format!("element:{}", p.facility)),
            string(&p.facility),
            string(&f.display_name),
            string(&p.model),
            string(&p.facility)
        );
        self.step.add(t.class.occurrence, &args)
    }

    /// The box of a facility without a mesh: its footprint (model frame) and height.
    fn facility_box(&self, prepared: &Prepared<'_>, f: &Facility) -> Body {
        match prepared.resolved.models.get(&f.placement.model) {
            Some(m) if f.placement.status != Status::Dummy => box_body(
                &m.footprint,
                [m.record.bounds.min[2], m.record.bounds.max[2]],
            ),
            _ => box_body(&extent_rect(&f.placement), [0.0, f.placement.extent_m[2]]),
        }
    }

    /// `Pset_Scan2twin` of an element.
    fn pset(&mut self, prepared: &Prepared<'_>, f: &Facility, element: Ref) {
        let p = &f.placement;
        let values = pset_values(prepared, f, self.scale);
        let props: Vec<Ref> = values
            .iter()
            .map(|(name, value)| {
                self.step.add(
                    "IfcPropertySingleValue",
                    &format!("{},$,{value},$", string(name)),
                )
            })
            .collect();
        let pset = self.step.add(
            "IfcPropertySet",
            &format!(
                "{},$,'Pset_Scan2twin',{},{}",
                self.id(&format!("pset:{}", p.facility)),
                opt_string(None),
                list(&props)
            ),
        );
        let args = format!(
            "{},$,$,$,({element}),{pset}",
            self.id(&format!("pset-rel:{}", p.facility))
        );
        self.step.add("IfcRelDefinesByProperties", &args);
    }
}

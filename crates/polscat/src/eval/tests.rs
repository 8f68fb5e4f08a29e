use super::*;
use crate::parse_model;

const WHITE: &str = "[[component]]\ntype = \"diffuse\"\nn = 1.5\nreflectance = 0.93\n";

#[test]
fn a_scan_includes_its_stop_when_it_falls_on_the_grid() {
    let s: Scan = "-10:10:5".parse().unwrap();
    assert_eq!(
        s.angles().collect::<Vec<_>>(),
        [-10.0, -5.0, 0.0, 5.0, 10.0]
    );
    let s: Scan = "0:1:0.1".parse().unwrap();
    assert_eq!(s.len(), 11);
    let s: Scan = "0:10:3".parse().unwrap();
    assert_eq!(s.angles().last(), Some(9.0));
    let down: Scan = "10:0:-5".parse().unwrap();
    assert_eq!(down.angles().collect::<Vec<_>>(), [10.0, 5.0, 0.0]);
}

#[test]
fn bad_scans_are_refused_naming_the_field() {
    let err = |t: &str| t.parse::<Scan>().unwrap_err().to_string();
    assert!(err("0:10").contains("START:STOP:STEP"));
    assert!(err("0:x:1").starts_with("STOP: 'x'"));
    assert!(err("0:10:inf").contains("finite"));
    assert!(err("0:10:0").contains("STEP must not be 0"));
    assert!(err("0:10:-1").contains("goes away"));
    assert!(err("0:100:10").contains("STOP 100°"));
    assert!(err("0:90:1e-7").contains("too many"));
}

#[test]
fn columns_follow_the_output_and_the_standard_errors() {
    let model = parse_model(WHITE, "w.toml").unwrap();
    let scan = Geometries::Scan {
        theta_i: 10.0,
        scan: "0:10:5".parse().unwrap(),
        phi_s: 0.0,
    };
    for (output, stderr, width, last) in [
        (Output::Mueller, false, 19, "m33"),
        (Output::Mueller, true, 35, "se33"),
        (Output::Stokes(Polarization::S), true, 11, "V_se"),
        (Output::Parameters(Polarization::S), false, 11, "docp"),
        (Output::Parameters(Polarization::S), true, 19, "docp_se"),
    ] {
        let request = EvalRequest::new(scan.clone(), output).with_stderr(stderr);
        let plan = EvalPlan::new(&model, request).unwrap();
        let columns = plan.columns();
        assert_eq!(columns.len(), width);
        assert_eq!(columns.last().map(String::as_str), Some(last));
        let rows = plan.run(&|_| {}).unwrap().rows().unwrap();
        let mut values = Vec::new();
        rows[1].push_values(stderr, &mut values);
        assert_eq!(values.len(), width, "{output:?}");
    }
}

#[test]
fn rows_are_the_models_mueller_matrix_at_each_geometry() {
    let model = parse_model(WHITE, "w.toml").unwrap();
    let request = EvalRequest::new(
        Geometries::Degrees {
            theta_i: vec![60.0, 30.0],
            theta_s: vec![-20.0, 45.0],
            phi_s: vec![0.0, 10.0],
        },
        Output::Mueller,
    );
    let plan = EvalPlan::new(&model, request).unwrap();
    let rows = plan.run(&|_| {}).unwrap().rows().unwrap();
    let g = Geometry::from_degrees(60.0, -20.0, 0.0).unwrap();
    assert_eq!(
        rows[0].value,
        Value::Mueller(Estimate::exact(model.mueller(&g)))
    );
    assert_eq!(rows[0].geometry.evaluated_degrees(), (60.0, 20.0, 180.0));
}

#[test]
fn the_first_invalid_geometry_is_reported_with_its_index() {
    let model = parse_model(WHITE, "w.toml").unwrap();
    let n = 2000;
    let mut theta_s = vec![10.0; n];
    theta_s[1500] = 95.0;
    theta_s[1700] = f64::NAN;
    let request = EvalRequest::new(
        Geometries::Degrees {
            theta_i: vec![30.0; n],
            theta_s,
            phi_s: vec![0.0; n],
        },
        Output::Mueller,
    );
    let plan = EvalPlan::new(&model, request).unwrap();
    let err = plan.run(&|_| {}).unwrap().rows().unwrap_err();
    assert_eq!(
        err,
        PlanError::Geometry {
            index: 1500,
            error: GeometryError::Scattering(95.0)
        }
    );
    let lengths = EvalRequest::new(
        Geometries::Degrees {
            theta_i: vec![30.0; 2],
            theta_s: vec![0.0],
            phi_s: vec![0.0; 2],
        },
        Output::Mueller,
    );
    assert_eq!(
        EvalPlan::new(&model, lengths).unwrap_err(),
        PlanError::Lengths(2, 1, 2)
    );
}

#[test]
fn parameters_do_not_depend_on_asking_for_standard_errors() {
    // Maxwell–Beard light seen at φs = 90° here is unpolarized for p incident light;
    // its η (undefined) must still come out the same with and without errors.
    let model = parse_model(
        include_str!("../../../../examples/maxwell-beard.toml"),
        "mb.toml",
    )
    .unwrap();
    let rows = || {
        Geometries::Rows(vec![
            GeometryRow::from_degrees(45.0, -86.0, 90.0).unwrap(),
            GeometryRow::from_degrees(45.0, 30.0, 15.0).unwrap(),
        ])
    };
    let parameters = |stderr: bool| -> Vec<(Stokes, PolarizationParameters)> {
        let request =
            EvalRequest::new(rows(), Output::Parameters(Polarization::P)).with_stderr(stderr);
        let plan = EvalPlan::new(&model, request).unwrap();
        let rows = plan.run(&|_| {}).unwrap().rows().unwrap();
        rows.iter()
            .map(|r| match r.value {
                Value::Parameters { stokes, value, .. } => (stokes.value, value),
                v => panic!("{v:?}"),
            })
            .collect()
    };
    let (without, with) = (parameters(false), parameters(true));
    assert_eq!(without, with);
    for ((_, a), (_, b)) in without.iter().zip(&with) {
        assert_eq!(a.eta.to_bits(), b.eta.to_bits(), "{a:?} {b:?}");
    }
}

#[test]
fn a_plan_in_another_basis_writes_the_matrix_and_the_stokes_vector_in_it() {
    // Off the plane of incidence xyxy differs from psps; the Stokes vector in xyxy is
    // the xyxy matrix applied to the incident state given in xyxy.
    let model = parse_model(WHITE, "w.toml").unwrap();
    let rows = vec![GeometryRow::from_degrees(40.0, 30.0, 60.0).unwrap()];
    let run = |output, basis| {
        let request = EvalRequest::new(Geometries::Rows(rows.clone()), output)
            .with_stderr(true)
            .with_basis(basis);
        let plan = EvalPlan::new(&model, request).unwrap();
        plan.run(&|_| {}).unwrap().row(0).unwrap().value
    };
    let g = rows[0].geometry;
    let change = Basis::Xyxy.change(&g, model.mode()).unwrap();
    let Value::Mueller(m) = run(Output::Mueller, Basis::Xyxy) else {
        unreachable!()
    };
    assert_eq!(m.value, change.mueller(&model.mueller(&g)));
    assert!((m.value - model.mueller(&g)).abs().max() > 1e-3 * m.value[(0, 0)]);
    let Value::Stokes(s) = run(Output::Stokes(Polarization::S), Basis::Xyxy) else {
        unreachable!()
    };
    let want = m.value * Polarization::S.stokes();
    assert!(
        (s.value - want).abs().max() < 1e-15,
        "{:?} {want:?}",
        s.value
    );
    let Value::Mueller(p) = run(Output::Mueller, Basis::Psps) else {
        unreachable!()
    };
    assert_eq!(p.value, model.mueller(&g));
}

#[test]
fn the_plane_basis_at_back_scattering_is_refused_naming_the_row() {
    let model = parse_model(WHITE, "w.toml").unwrap();
    // θs = −20° at θi = 20° is back along the incident ray: the third angle of the scan.
    let scan = Geometries::Scan {
        theta_i: 20.0,
        scan: "-40:40:10".parse().unwrap(),
        phi_s: 0.0,
    };
    let request = EvalRequest::new(scan.clone(), Output::Mueller).with_basis(Basis::Plane);
    let err = EvalPlan::new(&model, request).unwrap_err();
    assert!(
        matches!(
            err,
            PlanError::Basis {
                index: 2,
                basis: Basis::Plane,
                ..
            }
        ),
        "{err:?}"
    );
    assert!(err
        .to_string()
        .starts_with("row 3: the plane basis is undefined"));
    for basis in [Basis::Psps, Basis::Xyxy] {
        let request = EvalRequest::new(scan.clone(), Output::Mueller).with_basis(basis);
        assert!(EvalPlan::new(&model, request).is_ok());
    }
    let degrees = EvalRequest::new(
        Geometries::Degrees {
            theta_i: vec![20.0; 3],
            theta_s: vec![10.0, 20.0, 95.0],
            phi_s: vec![0.0, 180.0, 0.0],
        },
        Output::Stokes(Polarization::P),
    )
    .with_basis(Basis::Plane);
    let err = EvalPlan::new(&model, degrees).unwrap_err();
    assert!(matches!(err, PlanError::Basis { index: 1, .. }), "{err:?}");
}

#[test]
fn totally_diffuse_light_leaving_along_the_normal_is_unpolarized() {
    // At normal incidence and exit the smooth surface transmits both states alike and
    // the totally diffuse interior keeps no polarization: s light comes back
    // unpolarized, with no standard error (a closed form).
    let model = parse_model(WHITE, "w.toml").unwrap();
    let request = EvalRequest::new(
        Geometries::Rows(vec![GeometryRow::from_degrees(0.0, 0.0, 0.0).unwrap()]),
        Output::Parameters(Polarization::S),
    )
    .with_stderr(true);
    let plan = EvalPlan::new(&model, request).unwrap();
    let row = plan.run(&|_| {}).unwrap().row(0).unwrap();
    let Value::Parameters { value, stderr, .. } = row.value else {
        panic!("{row:?}")
    };
    assert!(value.dop.abs() < 1e-12, "{value:?}");
    assert_eq!(stderr.map(|s| s.brdf), Some(0.0));
}

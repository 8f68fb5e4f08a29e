//! A `wavelength` column in a geometry or measured-data file: each row is evaluated with
//! the model built at its wavelength (once per distinct wavelength), overriding the model
//! file's `wavelength` and any wavelength the caller gives.

use polscat::config::{parse_model_at, ModelSource};
use polscat::data::{parse_measured, read_geometries, GeometryRow};
use polscat::dispersion::Spectrum;
use polscat::eval::{EvalPlan, EvalRequest, Geometries, Output, PlanError, Value};
use polscat::fit::ScanFit;
use polscat::Polarization;

/// A coated, dispersive binder with a Monte Carlo subsurface term, so that both the
/// closed-form and the batched paths of a plan see several wavelengths.
const PAINT: &str = "wavelength = 0.55
[[component]]
type = \"facet\"
n = { cauchy = [1.5, 0.004] }
slopes = { distribution = \"gaussian\", rms = 0.2 }
films = [{ n = 1.38, thickness = 0.1 }]
[[component]]
type = \"rough-subsurface\"
n = { cauchy = [1.5, 0.004] }
slopes = { distribution = \"gaussian\", rms = 0.2 }
g = 0.4
reflectance = 0.5
samples = 64
seed = 7
";

const GEOMETRIES: &str = "theta_i,theta_s,phi_s,wavelength
30,20,0,0.45
30,40,0,0.65
30,60,180,0.45
45,10,90,
45,30,0,0.65
";

/// A scratch directory, removed when dropped.
struct Dir(std::path::PathBuf);

impl Dir {
    fn new(test: &str) -> Dir {
        let dir = std::env::temp_dir().join(format!("polscat-rows-{}-{test}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        Dir(dir)
    }

    fn path(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn rows(test: &str) -> (Dir, Vec<GeometryRow>) {
    let dir = Dir::new(test);
    let path = dir.path().join("geometries.csv");
    std::fs::write(&path, GEOMETRIES).unwrap();
    let rows = read_geometries(&path).unwrap();
    (dir, rows)
}

fn mueller_rows(plan: &EvalPlan<'_>) -> Vec<polscat::Mueller> {
    plan.run(&|_| {})
        .unwrap()
        .rows()
        .unwrap()
        .iter()
        .map(|r| match r.value {
            Value::Mueller(e) => e.value,
            _ => unreachable!("a Mueller request"),
        })
        .collect()
}

#[test]
fn a_geometry_file_with_mixed_wavelength_rows_equals_row_by_row_models_at_those_wavelengths() {
    let (_dir, rows) = rows("mixed");
    assert_eq!(
        rows.iter().map(|r| r.wavelength).collect::<Vec<_>>(),
        [Some(0.45), Some(0.65), Some(0.45), None, Some(0.65)]
    );
    // A row without a wavelength takes the caller's (0.5 here), not the file's 0.55.
    let source = ModelSource::parse(PAINT, "paint.toml")
        .unwrap()
        .with_wavelength(Some(0.5))
        .unwrap();
    let request = EvalRequest::new(Geometries::Rows(rows.clone()), Output::Mueller);
    let plan = EvalPlan::from_source(&source, request).unwrap();
    assert_eq!(plan.models().len(), 3, "one model per distinct wavelength");
    let got = mueller_rows(&plan);
    for (row, m) in rows.iter().zip(&got) {
        let w = row.wavelength.unwrap_or(0.5);
        let model = parse_model_at(PAINT, "paint.toml", Some(w)).unwrap();
        assert_eq!(*m, model.estimate(&row.geometry).value, "{row:?}");
    }
    // The wavelength matters: the two rows at θi = 30° in the plane differ from the same
    // geometries at one wavelength.
    let one = ModelSource::parse(PAINT, "paint.toml").unwrap();
    let flat: Vec<GeometryRow> = rows.iter().map(|r| r.with_wavelength(None)).collect();
    let at_one = EvalPlan::from_source(
        &one,
        EvalRequest::new(Geometries::Rows(flat), Output::Mueller),
    )
    .unwrap();
    assert_eq!(at_one.models().len(), 1);
    assert_ne!(mueller_rows(&at_one)[0], got[0]);
}

#[test]
fn rows_at_several_wavelengths_are_bit_identical_on_any_number_of_threads() {
    let (_dir, rows) = rows("threads");
    let source = ModelSource::parse(PAINT, "paint.toml").unwrap();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let request = EvalRequest::new(
                    Geometries::Rows(rows.clone()),
                    Output::Parameters(Polarization::S),
                )
                .with_stderr(true);
                let plan = EvalPlan::from_source(&source, request).unwrap();
                plan.run(&|_| {}).unwrap().rows().unwrap()
            })
    };
    assert_eq!(run(1), run(3));
}

#[test]
fn a_wavelength_list_gives_each_geometry_its_model_and_must_match_the_geometries() {
    let source = ModelSource::parse(PAINT, "paint.toml").unwrap();
    let geometries = || Geometries::Degrees {
        theta_i: vec![30.0, 30.0],
        theta_s: vec![20.0, 20.0],
        phi_s: vec![0.0, 0.0],
    };
    let request = EvalRequest::new(geometries(), Output::Mueller).with_wavelengths(vec![0.45, 0.7]);
    let plan = EvalPlan::from_source(&source, request).unwrap();
    let got = mueller_rows(&plan);
    let g = polscat::Geometry::from_degrees(30.0, 20.0, 0.0).unwrap();
    for (m, w) in got.iter().zip([0.45, 0.7]) {
        let model = parse_model_at(PAINT, "paint.toml", Some(w)).unwrap();
        assert_eq!(*m, model.estimate(&g).value, "λ = {w}");
    }
    let e = EvalPlan::from_source(
        &source,
        EvalRequest::new(geometries(), Output::Mueller).with_wavelengths(vec![0.45]),
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            PlanError::Wavelengths {
                wavelengths: 1,
                geometries: 2
            }
        ),
        "{e}"
    );
    // A plan of one built model cannot honour a wavelength per row.
    let model = source.model().unwrap();
    let (_dir, rows) = rows("list");
    let e = EvalPlan::new(
        &model,
        EvalRequest::new(Geometries::Rows(rows), Output::Mueller),
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("row 1") && e.to_string().contains("wavelength"),
        "{e}"
    );
}

#[test]
fn a_row_outside_a_table_of_the_model_is_an_error_naming_the_row_and_the_file() {
    let dir = Dir::new("table");
    std::fs::write(
        dir.path().join("binder.csv"),
        "wavelength,n\n0.4,1.52\n0.7,1.50\n",
    )
    .unwrap();
    let origin = dir.path().join("paint.toml").display().to_string();
    let text = "[[component]]\ntype = \"facet\"\nn = { table = \"binder.csv\" }\n\
                slopes = { distribution = \"gaussian\", rms = 0.2 }\n";
    let source = ModelSource::parse(text, &origin).unwrap();
    let rows = vec![
        GeometryRow::from_degrees(30.0, 20.0, 0.0).unwrap(),
        GeometryRow::from_degrees(30.0, 20.0, 0.0)
            .unwrap()
            .with_wavelength(Some(0.9)),
    ];
    let e = EvalPlan::from_source(
        &source,
        EvalRequest::new(Geometries::Rows(rows), Output::Mueller),
    )
    .unwrap_err()
    .to_string();
    for needle in [
        "row 2",
        "0.9",
        "binder.csv",
        "component[0] (facet)",
        "key 'n'",
    ] {
        assert!(e.contains(needle), "{needle}: {e}");
    }
}

#[test]
fn a_fit_compares_each_data_row_with_the_model_at_its_wavelength() {
    let text = "[[component]]\ntype = \"facet\"\nn = { cauchy = [1.5, 0.004] }\n\
                slopes = { distribution = \"gaussian\", rms = 0.2 }\n\
                [[component]]\ntype = \"lambertian\"\nreflectance = 0.3\n";
    let data = parse_measured(
        "wavelength,theta_i,theta_s,phi_s,brdf\n0.45,30,20,0,0.5\n0.7,30,20,0,0.5\n0.45,30,40,0,0.2\n,30,50,0,0.1\n",
        "scan.csv",
        Polarization::S,
    )
    .unwrap();
    let fit = ScanFit::new(text, "paint.toml", &data, &["reflectance".parse().unwrap()])
        .unwrap()
        .with_wavelength(Some(0.6))
        .unwrap();
    assert_eq!(fit.wavelengths(), [Some(0.45), Some(0.7), None]);
    let n = Spectrum::Cauchy(vec![1.5, 0.004]);
    for c in fit.compare(&fit.start()).unwrap() {
        let w = c.row.wavelength.unwrap_or(0.6);
        let numbers = text.replace(
            "{ cauchy = [1.5, 0.004] }",
            &format!("{:?}", n.at(w).unwrap()),
        );
        let model = polscat::parse_model(&numbers, "numbers").unwrap();
        let s = model.mueller(&c.row.geometry) * Polarization::S.stokes();
        assert_eq!(
            c.model,
            polscat::PolarizationParameters::of(&s).brdf,
            "{:?}",
            c.row
        );
    }
}

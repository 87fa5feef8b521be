//! `stance plot` on real recordings: `stance compare --record` walks two controllers in
//! lockstep with the logger in the set, then `stance plot` draws one recording and both side
//! by side. Every PNG must decode, and inside each panel's plotting area (from the
//! `figures.json` index) every series must show in its own colour, over many pixel rows
//! where the quantity moves.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use stance_tests::{bin, scratch_dir};

/// The two recordings of one `stance compare --record --recovery 10` (pd, id-clf-qp-exact;
/// 6 s each, one swing pushed after 3 s).
fn recordings() -> &'static (PathBuf, PathBuf) {
    static REC: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    REC.get_or_init(|| {
        let dir = scratch_dir("plot-rec");
        let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/sim.toml");
        let out = Command::new(bin("stance"))
            .args(["compare", config, "--controllers", "pd,id-clf-qp-exact"])
            .args([
                "--duration",
                "6",
                "--warmup",
                "1",
                "--recovery",
                "10",
                "--record",
            ])
            .arg(&dir)
            .output()
            .expect("run stance compare");
        assert!(
            out.status.success(),
            "stance compare --record: {}\n{}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        );
        let a = dir.join("pd-seed1.mcap");
        let b = dir.join("id-clf-qp-exact-seed1.mcap");
        for f in [&a, &b] {
            assert!(
                f.exists(),
                "stance compare --record did not write {}",
                f.display()
            );
        }
        (a, b)
    })
}

fn plot(files: &[&Path], out: &Path) -> std::process::Output {
    Command::new(bin("stance"))
        .arg("plot")
        .args(files)
        .arg("--out")
        .arg(out)
        .output()
        .expect("run stance plot")
}

/// A decoded PNG, RGB.
struct Image {
    width: usize,
    height: usize,
    rgb: Vec<[u8; 3]>,
}

fn decode(path: &Path) -> Image {
    let f = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut reader = png::Decoder::new(std::io::BufReader::new(f))
        .read_info()
        .unwrap_or_else(|e| panic!("{}: not a PNG: {e}", path.display()));
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.bit_depth, png::BitDepth::Eight, "{}", path.display());
    let step = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        other => panic!("{}: colour type {other:?}", path.display()),
    };
    let rgb = buf[..info.buffer_size()]
        .chunks_exact(step)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    Image {
        width: info.width as usize,
        height: info.height as usize,
        rgb,
    }
}

/// Pixels of exactly `rgb` inside `area` = [x0, x1, y0, y1): their count and the number of
/// distinct rows they lie on.
fn pixels(img: &Image, area: [i64; 4], rgb: [u8; 3]) -> (usize, usize) {
    let mut rows = BTreeSet::new();
    let n = pixel_rows(img, area, rgb, &mut rows);
    (n, rows.len())
}

/// Pixels of exactly `rgb` inside `area`, their rows added to `rows`.
fn pixel_rows(img: &Image, area: [i64; 4], rgb: [u8; 3], rows: &mut BTreeSet<usize>) -> usize {
    let [x0, x1, y0, y1] = area.map(|v| v.max(0) as usize);
    let mut n = 0;
    for y in y0..y1.min(img.height) {
        for x in x0..x1.min(img.width) {
            if img.rgb[y * img.width + x] == rgb {
                n += 1;
                rows.insert(y);
            }
        }
    }
    n
}

/// The figures of an index, checked: every file decodes at the default size and every
/// series of every panel shows. Returns the file names.
fn check_figures(out: &Path, flat_ok: &[&str]) -> Vec<String> {
    let index: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("figures.json")).unwrap()).unwrap();
    let mut files = Vec::new();
    for fig in index.as_array().unwrap() {
        let file = fig["file"].as_str().unwrap().to_string();
        let img = decode(&out.join(&file));
        assert_eq!((img.width, img.height), (1600, 1000), "{file}");
        for panel in fig["panels"].as_array().unwrap() {
            let title = panel["title"].as_str().unwrap();
            let area: Vec<i64> = panel["area"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_i64().unwrap())
                .collect();
            let area = [area[0], area[1], area[2], area[3]];
            let height = (area[3] - area[2]) as usize;
            assert!(
                height > 100 && area[1] - area[0] > 300,
                "{file} / {title}: area {area:?}"
            );
            // Rows of every series of the panel together (see the overlay note below).
            let mut panel_rows = BTreeSet::new();
            for s in panel["series"].as_array().unwrap() {
                let name = s["name"].as_str().unwrap();
                let rgb: Vec<u8> = s["rgb"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_u64().unwrap() as u8)
                    .collect();
                let (n, rows) = pixels(&img, area, [rgb[0], rgb[1], rgb[2]]);
                pixel_rows(&img, area, [rgb[0], rgb[1], rgb[2]], &mut panel_rows);
                // A legend swatch is 20 × 2 px: a drawn curve is far more (in an overlay of
                // controllers a later curve may cover part of an earlier one).
                let least = if file.starts_with("compare") { 60 } else { 150 };
                assert!(
                    n >= least,
                    "{file} / {title} / {name}: only {n} pixels of its colour"
                );
                let flat = flat_ok.iter().any(|f| file.contains(f));
                // The joint angles swing through a stride: their curves must span many pixel
                // rows. (V̇'s bound, a force or a torque may be nearly constant in a run.) In
                // an overlay of controllers, curves that coincide cover each other — every
                // controller's swing runs the same PD, so its swing curves are one — and the
                // spread is checked on the panel's curves together.
                if !flat && file.contains("joints") && !file.starts_with("compare") {
                    // The curve moves: it spans many pixel rows, not one flat line.
                    assert!(
                        rows * 10 >= height,
                        "{file} / {title} / {name}: on {rows} of {height} rows only"
                    );
                }
            }
            let flat = flat_ok.iter().any(|f| file.contains(f));
            if !flat && file.contains("joints") && file.starts_with("compare") {
                assert!(
                    panel_rows.len() * 10 >= height,
                    "{file} / {title}: the curves lie on {} of {height} rows only",
                    panel_rows.len()
                );
            }
        }
        // Lines are clipped to their panels: no pixel of a series' colour outside every
        // plotting area (give or take the width of a line) (titles, captions, axes and the margins between panels are clear).
        // The grey of the references and limits is left out: the axes' labels are grey too.
        let areas: Vec<[usize; 4]> = fig["panels"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| {
                let a: Vec<usize> = p["area"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_i64().unwrap().max(0) as usize)
                    .collect();
                [a[0], a[1], a[2], a[3]]
            })
            .collect();
        let colours: BTreeSet<[u8; 3]> = fig["panels"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|p| p["series"].as_array().unwrap().iter())
            .map(|s| {
                let c: Vec<u8> = s["rgb"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_u64().unwrap() as u8)
                    .collect();
                [c[0], c[1], c[2]]
            })
            .filter(|c| *c != [90, 90, 90])
            .collect();
        let mut outside = 0;
        for y in 0..img.height {
            for x in 0..img.width {
                // 6 px to spare: a 3 px line is 1 px wider than its clipped path, and the
                // miter of a sharp turn just inside the edge reaches a few px further.
                let inside = areas.iter().any(|a| {
                    (a[0].saturating_sub(6)..a[1] + 6).contains(&x)
                        && (a[2].saturating_sub(6)..a[3] + 6).contains(&y)
                });
                if !inside && colours.contains(&img.rgb[y * img.width + x]) {
                    outside += 1;
                }
            }
        }
        assert_eq!(
            outside, 0,
            "{file}: {outside} pixels of a series' colour outside the plotting areas"
        );
        files.push(file);
    }
    files
}

#[test]
fn plot_of_one_recording_draws_every_figure_with_its_curves() {
    let _machine = stance_tests::machine::shared();
    let (_, exact) = recordings();
    let out = scratch_dir("plot-one");
    let o = plot(&[exact], &out);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "stance plot: {}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    let files = check_figures(&out, &[]);
    let stem = "id-clf-qp-exact-seed1";
    let expected: Vec<String> = [
        "joints-vs-time",
        "joints-vs-phase",
        "clf",
        "torque",
        "force",
        "summed-force",
        "recovery",
        "latency",
    ]
    .iter()
    .map(|f| format!("{stem}-{f}.png"))
    .collect();
    assert_eq!(files, expected);
    for f in &files {
        assert!(
            stdout.contains(f.as_str()),
            "stdout does not list {f}:\n{stdout}"
        );
    }
    // Stance is shaded: the light grey fills a good part of the time panels.
    let img = decode(&out.join(format!("{stem}-joints-vs-time.png")));
    let index: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("figures.json")).unwrap()).unwrap();
    let a: Vec<i64> = index[0]["panels"][0]["area"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_i64().unwrap())
        .collect();
    let (shade, _) = pixels(&img, [a[0], a[1], a[2], a[3]], [225, 225, 225]);
    let total = ((a[1] - a[0]) * (a[3] - a[2])) as usize;
    assert!(
        shade * 5 > total,
        "stance shading covers {shade} of {total} pixels"
    );
    assert!(
        shade * 10 < total * 9,
        "stance shading covers everything: {shade} of {total}"
    );
}

#[test]
fn plot_of_compare_recordings_draws_the_controllers_side_by_side() {
    let _machine = stance_tests::machine::shared();
    let (pd, exact) = recordings();
    let out = scratch_dir("plot-compare");
    let o = plot(&[pd, exact], &out);
    assert!(
        o.status.success(),
        "stance plot: {}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    // PD runs no QP: its V̇ and bound may be constant.
    let files = check_figures(&out, &["pd-seed1-clf", "compare-clf"]);
    for f in [
        "compare-joints-vs-phase.png",
        "compare-clf.png",
        "compare-torque.png",
        "compare-latency.png",
        "compare-recovery.png",
    ] {
        assert!(files.iter().any(|x| x == f), "no {f} among {files:?}");
    }
    // The panels and the legends name the controllers by their kind.
    let index = std::fs::read_to_string(out.join("figures.json")).unwrap();
    for label in ["\"pd\"", "\"id-clf-qp-exact\""] {
        assert!(index.contains(label), "no series labelled {label}");
    }
}

#[test]
fn plot_errors_say_what_is_missing() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("plot-errors");
    let out = dir.join("figs");
    let err = |o: std::process::Output| {
        assert_eq!(o.status.code(), Some(1));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let missing = dir.join("nothing-here.mcap");
    let e = err(plot(&[&missing], &out));
    assert!(
        e.contains("cannot open") && e.contains("nothing-here.mcap"),
        "{e}"
    );
    let text = dir.join("notes.mcap");
    std::fs::write(&text, "not an mcap file\n").unwrap();
    let e = err(plot(&[&text], &out));
    assert!(e.contains("not an MCAP recording"), "{e}");
    // A recording without a controller: the plant and the logger only (config/log-test.toml,
    // which writes runs/<run-id>.mcap under the working directory).
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/log-test.toml");
    let o = Command::new(bin("stance"))
        .current_dir(&dir)
        .args(["run", config, "--run-id", "plot-nodiag"])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "stance run: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let e = err(plot(&[&dir.join("runs/plot-nodiag.mcap")], &out));
    assert!(
        e.contains("no diag/controller samples") && e.contains("sensors/raw"),
        "{e}"
    );
    assert!(!out.join("figures.json").exists());
}

//! Every demonstration-validation error names the file and the row.
use tasl::lfd::model::LearnedModel;

type Edit = Box<dyn Fn(&mut serde_json::Value)>;
use tasl::lfd::synth::{synthesize, SynthConfig};
use tasl::lfd::{learn, Demonstration, LatentChoice, LearnOptions, LfdError, PreprocessOptions};

const HEADER: &str = "t,px,py,pz,qx,qy,qz,qw,fx,fy,fz,mx,my,mz";

fn rows(n: usize) -> Vec<String> {
    (0..n)
        .map(|i| {
            format!(
                "{},{},0,0,0,0,0,1,0,0,0,0,0,0",
                i as f64 * 0.01,
                i as f64 * 0.001
            )
        })
        .collect()
}

fn csv(header: &str, rows: &[String]) -> String {
    let mut s = format!("{header}\n");
    for r in rows {
        s.push_str(r);
        s.push('\n');
    }
    s
}

fn err(text: &str) -> String {
    Demonstration::from_csv_str("demo_x.csv", text)
        .expect_err("must fail")
        .to_string()
}

#[test]
fn valid_file_parses_with_columns_in_any_order() {
    let d = Demonstration::from_csv_str("ok.csv", &csv(HEADER, &rows(20))).unwrap();
    assert_eq!(d.len(), 20);
    // Reordered header: swap px and t in header and data.
    let reordered: Vec<String> = rows(20)
        .iter()
        .map(|r| {
            let mut f: Vec<&str> = r.split(',').collect();
            f.swap(0, 1);
            f.join(",")
        })
        .collect();
    let h = "px,t,py,pz,qx,qy,qz,qw,fx,fy,fz,mx,my,mz";
    let d2 = Demonstration::from_csv_str("ok2.csv", &csv(h, &reordered)).unwrap();
    assert_eq!(d2.t, d.t);
    assert_eq!(d2.position, d.position);
}

#[test]
fn missing_column() {
    let e = err(&csv("t,px,py,pz,qx,qy,qz,qw,fx,fy,mx,my,mz", &rows(20)));
    assert!(
        e.contains("demo_x.csv") && e.contains("line 1") && e.contains("`fz`"),
        "{e}"
    );
}

#[test]
fn extra_columns_are_ignored_and_listed() {
    let plain = Demonstration::from_csv_str("ok.csv", &csv(HEADER, &rows(20))).unwrap();
    assert!(plain.ignored_columns.is_empty());
    // A logger's sequence number in front, a frame id at the end; pandas' unnamed index column.
    let extended: Vec<String> = rows(20)
        .iter()
        .enumerate()
        .map(|(i, r)| format!("{i},{r},world,{}", 2 * i))
        .collect();
    let d = Demonstration::from_csv_str("x.csv", &csv(&format!("seq,{HEADER},frame,"), &extended))
        .unwrap();
    assert_eq!(d.ignored_columns, ["seq", "frame", ""]);
    assert_eq!(d.t, plain.t);
    assert_eq!(d.position, plain.position);
    assert_eq!(d.force, plain.force);
}

#[test]
fn misspelt_column_is_reported_missing_with_a_hint() {
    let e = err(&csv("t,px,py,pz,qx,qy,qz,qw,fxx,fy,fz,mx,my,mz", &rows(20)));
    assert!(
        e.contains("demo_x.csv")
            && e.contains("line 1")
            && e.contains("missing column `fx`")
            && e.contains("`fxx`"),
        "{e}"
    );
    let e = err(&csv("t,px,py,pz,qx,qy,qz,qw,f_x,fy,fz,mx,my,mz", &rows(20)));
    assert!(e.contains("`f_x` meant to be `fx`"), "{e}");
    // Nothing similar: no hint.
    let e = err(&csv(
        "t,px,py,pz,qx,qy,qz,qw,temp,fy,fz,mx,my,mz",
        &rows(20),
    ));
    assert!(
        e.contains("missing column `fx`") && !e.contains("meant"),
        "{e}"
    );
}

#[test]
fn duplicate_columns() {
    let e = err(&csv(
        "t,px,py,pz,qx,qy,qz,qw,fx,fy,fz,mx,my,mz,px",
        &rows(20),
    ));
    assert!(
        e.contains("demo_x.csv") && e.contains("more than once") && e.contains("`px`"),
        "{e}"
    );
    // Case-insensitive names: `PX` is `px` again.
    let e = err(&csv(&format!("{HEADER},PX"), &rows(20)));
    assert!(e.contains("more than once"), "{e}");
}

#[test]
fn exports_from_other_tools_parse_to_the_same_data() {
    let plain = Demonstration::from_csv_str("ok.csv", &csv(HEADER, &rows(20))).unwrap();
    let variants: Vec<(&str, String)> = vec![
        ("crlf", csv(HEADER, &rows(20)).replace('\n', "\r\n")),
        ("bom", format!("\u{feff}{}", csv(HEADER, &rows(20)))),
        (
            "tabs",
            csv(&HEADER.replace(',', "\t"), &rows(20)).replace(',', "\t"),
        ),
        (
            "semicolons",
            csv(&HEADER.replace(',', ";"), &rows(20)).replace(',', ";"),
        ),
        (
            "quoted header",
            csv(
                &HEADER
                    .split(',')
                    .map(|c| format!("\"{c}\""))
                    .collect::<Vec<_>>()
                    .join(","),
                &rows(20),
            ),
        ),
        ("upper case", csv(&HEADER.to_uppercase(), &rows(20))),
        (
            "spaces",
            csv(&HEADER.replace(',', ", "), &rows(20)).replace(',', " , "),
        ),
    ];
    for (what, text) in variants {
        let d = Demonstration::from_csv_str(what, &text).unwrap_or_else(|e| panic!("{what}: {e}"));
        assert_eq!(d.t, plain.t, "{what}");
        assert_eq!(d.position, plain.position, "{what}");
        assert_eq!(d.orientation, plain.orientation, "{what}");
        assert!(
            d.ignored_columns.is_empty(),
            "{what}: {:?}",
            d.ignored_columns
        );
    }
    // Decimal commas with semicolons are not numbers: the row and column are named.
    let text = csv(&HEADER.replace(',', ";"), &rows(20))
        .replace(',', ";")
        .replace("0.01", "0,01");
    let e = err(&text);
    assert!(e.contains("row 2") && e.contains("`t`"), "{e}");
}

#[test]
fn time_not_increasing() {
    let mut r = rows(20);
    r[6] = "0.05,0,0,0,0,0,0,1,0,0,0,0,0,0".into(); // row 7 repeats row 6's time
    let e = err(&csv(HEADER, &r));
    assert!(
        e.contains("demo_x.csv") && e.contains("row 7 (line 8)") && e.contains("does not increase"),
        "{e}"
    );
}

#[test]
fn nan_inf_and_garbage() {
    for (bad, what) in [
        ("NaN", "not finite"),
        ("inf", "not finite"),
        ("-inf", "not finite"),
        ("1.2.3", "cannot parse"),
        ("", "cannot parse"),
    ] {
        let mut r = rows(20);
        r[11] = format!("0.11,0,0,0,0,0,0,1,0,{bad},0,0,0,0");
        let e = err(&csv(HEADER, &r));
        assert!(
            e.contains("demo_x.csv")
                && e.contains("row 12 (line 13)")
                && e.contains("`fy`")
                && e.contains(what),
            "{bad}: {e}"
        );
    }
}

#[test]
fn wrong_field_count() {
    let mut r = rows(20);
    r[2] = "0.02,0,0,0,0,0,0,1,0,0,0,0,0".into();
    let e = err(&csv(HEADER, &r));
    assert!(
        e.contains("demo_x.csv") && e.contains("row 3 (line 4)") && e.contains("13 fields"),
        "{e}"
    );
}

#[test]
fn quaternion_norm() {
    let mut r = rows(20);
    r[4] = "0.04,0,0,0,0,0,0,1.02,0,0,0,0,0,0".into();
    let e = err(&csv(HEADER, &r));
    assert!(
        e.contains("demo_x.csv") && e.contains("row 5 (line 6)") && e.contains("norm 1.02"),
        "{e}"
    );
    // Within tolerance: normalized.
    let mut r = rows(20);
    r[4] = "0.04,0,0,0,0,0,0,1.005,0,0,0,0,0,0".into();
    let d = Demonstration::from_csv_str("a.csv", &csv(HEADER, &r)).unwrap();
    assert!((d.orientation[4].quaternion().norm() - 1.0).abs() < 1e-15);
}

#[test]
fn too_few_samples_and_empty() {
    let e = err(&csv(HEADER, &rows(5)));
    assert!(
        e.contains("demo_x.csv") && e.contains("row 5") && e.contains("at least 10"),
        "{e}"
    );
    let e = err("");
    assert!(e.contains("demo_x.csv") && e.contains("line 1"), "{e}");
}

#[test]
fn blank_lines_keep_line_numbers() {
    let mut text = csv(HEADER, &rows(3));
    text.push('\n');
    text.push_str("0.5,0,0,0,0,0,0,x,0,0,0,0,0,0\n");
    let e = err(&text);
    // Row 4 is on line 6 (line 5 is blank).
    assert!(e.contains("row 4 (line 6)"), "{e}");
}

#[test]
fn no_contact_names_file_and_rows() {
    let d = Demonstration::from_csv_str("free.csv", &csv(HEADER, &rows(40))).unwrap();
    let e = learn(&[d.clone(), d], &LearnOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("free.csv") && e.contains("rows 1-40") && e.contains("no contact"),
        "{e}"
    );
}

#[test]
fn contact_at_start_names_rows() {
    let r: Vec<String> = (0..40)
        .map(|i| {
            format!(
                "{},{},0,0,0,0,0,1,0,0,5,0,0,0",
                i as f64 * 0.01,
                i as f64 * 0.001
            )
        })
        .collect();
    let d = Demonstration::from_csv_str("pressed.csv", &csv(HEADER, &r)).unwrap();
    let e = learn(&[d.clone(), d], &LearnOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("pressed.csv") && e.contains("rows 1-1") && e.contains("approach"),
        "{e}"
    );
}

#[test]
fn single_noisy_sample_does_not_start_contact() {
    // A spike of 3 samples above the threshold in free space is debounced (k = 5).
    let mut demos = synthesize(&SynthConfig {
        demos: 3,
        ..SynthConfig::default()
    });
    let d = &mut demos[0];
    for i in 50..53 {
        d.force[i].z = 3.0;
    }
    let pre = tasl::lfd::preprocess::preprocess(d, &PreprocessOptions::default()).unwrap();
    assert!(pre.segments[1].start_index > 100, "{:?}", pre.segments[1]);
    // With debounce 1 the spike is a contact of its own: approach, spike, free, contact.
    let o = PreprocessOptions {
        debounce: 1,
        ..PreprocessOptions::default()
    };
    let cuts = tasl::lfd::preprocess::detect_transitions(d, &o);
    assert_eq!(&cuts[..2], &[50, 53]);
    let err = tasl::lfd::preprocess::preprocess(d, &o).unwrap_err();
    assert!(
        matches!(err, tasl::lfd::LfdError::SegmentCount { expected: 2, .. }),
        "{err}"
    );
}

#[test]
fn fewer_demonstrations_than_latent_plus_one() {
    let demos = synthesize(&SynthConfig {
        demos: 4,
        ..SynthConfig::default()
    });
    let o = LearnOptions {
        latent: LatentChoice::Fixed(4),
        ..LearnOptions::default()
    };
    let e = learn(&demos, &o).unwrap_err();
    assert!(
        matches!(
            e,
            LfdError::TooFewDemonstrations {
                found: 4,
                latent: 4,
                needed: 5
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("at least 5"));
}

#[test]
fn model_loading_names_the_key() {
    let demos = synthesize(&SynthConfig {
        demos: 4,
        ..SynthConfig::default()
    });
    let o = LearnOptions {
        latent: LatentChoice::Fixed(2),
        ..LearnOptions::default()
    };
    let (model, _) = learn(&demos, &o).unwrap();
    let json: serde_json::Value = serde_json::from_str(&model.to_json()).unwrap();
    let cases: Vec<(&str, Edit)> = vec![
        (
            "mean",
            Box::new(|v| {
                v["mean"].as_array_mut().unwrap().pop();
            }),
        ),
        (
            "basis",
            Box::new(|v| {
                v["basis"][3][2].as_array_mut().unwrap().pop();
            }),
        ),
        (
            "xi",
            Box::new(|v| {
                v["xi"][5] = serde_json::json!(0.0);
            }),
        ),
        (
            "signals",
            Box::new(|v| {
                v["signals"][0] = serde_json::json!("x");
            }),
        ),
        (
            "sigma2",
            Box::new(|v| {
                v["sigma2"] = serde_json::json!(-1.0);
            }),
        ),
        (
            "scaling",
            Box::new(|v| {
                v["scaling"]["factors"][2] = serde_json::json!(0.0);
            }),
        ),
    ];
    for (key, edit) in cases {
        let mut v = json.clone();
        edit(&mut v);
        let e = LearnedModel::from_json_str("m.json", &v.to_string())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("m.json") && e.contains(&format!("key `{key}`")),
            "{key}: {e}"
        );
    }
    // Non-finite numbers cannot be written in JSON; a huge literal overflows to inf in parsing
    // and is rejected as JSON or as a non-finite value.
    let text = model
        .to_json()
        .replacen("\"sigma2\": ", "\"sigma2\": 1e999", 1);
    assert!(LearnedModel::from_json_str("m.json", &text).is_err());
}

/// The debounce holds for a minimum time as well as a sample count: at 1 kHz with F/T noise
/// whose norm exceeds the 0.9 N threshold on about a third of the free-space samples, five
/// consecutive samples happen long before contact, while 20 ms of them do not.
#[test]
fn debounce_time_keeps_high_rate_noise_from_starting_contact() {
    let config = |force_noise| SynthConfig {
        demos: 3,
        seed: 21,
        rate_hz: 1000.0,
        force_noise,
        ..SynthConfig::default()
    };
    let clean = synthesize(&config(0.05));
    let noisy = synthesize(&config(0.5));
    let samples_only = PreprocessOptions {
        debounce_time: 0.0,
        ..PreprocessOptions::default()
    };
    let onset = |d: &Demonstration, o: &PreprocessOptions| {
        tasl::lfd::preprocess::detect_contact(d, o).unwrap()
    };
    let mut early = 0;
    for (c, n) in clean.iter().zip(&noisy) {
        let truth = onset(c, &PreprocessOptions::default());
        if onset(n, &samples_only) + 200 < truth {
            early += 1;
        }
        let found = onset(n, &PreprocessOptions::default());
        assert!(
            found.abs_diff(truth) <= 50,
            "contact at sample {found}, {truth} without noise (1 kHz)"
        );
    }
    eprintln!("{early} of {} fooled a 5-sample debounce", noisy.len());
    assert!(
        early > 0,
        "the noise must be strong enough to fool a 5-sample debounce"
    );
    let bad = PreprocessOptions {
        debounce_time: f64::NAN,
        ..PreprocessOptions::default()
    };
    let e = tasl::lfd::preprocess::preprocess(&clean[0], &bad).unwrap_err();
    assert!(e.to_string().contains("--debounce-time"), "{e}");
}

//! Unit tests of `columnar`.

use super::*;

fn roundtrip(csv_text: &str) -> (Vec<Vec<String>>, Vec<String>) {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let src = dir.join("results.csv");
    std::fs::write(&src, csv_text).unwrap();
    let out = dir.join(PARQUET);
    write_parquet(&src, File::create(&out).unwrap(), &out).unwrap();
    let mut rd = ParquetRows::open(&out).unwrap();
    let header = rd.headers().iter().map(str::to_string).collect();
    let mut rows = Vec::new();
    let mut rec = csv::StringRecord::new();
    while rd.read_record(&mut rec).unwrap() {
        rows.push(rec.iter().map(str::to_string).collect());
    }
    (rows, header)
}

#[test]
fn every_cell_reads_back_as_the_csv_held_it() {
    let text = "id,control.kp,E_av,status,nonconv,big,mixed\n\
                0,1000,0.5,ok,,9007199254740993,1\n\
                1,1500.5,,diverged,E_av T_L,2,x\n\
                2,2000,NaN,fallen,,3,0.0000001\n\
                3,-0,inf,ok,tau_p,4,\n";
    let (rows, header) = roundtrip(text);
    assert_eq!(
        header,
        [
            "id",
            "control.kp",
            "E_av",
            "status",
            "nonconv",
            "big",
            "mixed"
        ]
    );
    let want: Vec<Vec<String>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    assert_eq!(rows, want);
}

#[test]
fn columns_are_typed_only_where_the_text_round_trips() {
    let kinds = |cells: &[&str]| {
        let mut i = Infer::new();
        cells.iter().for_each(|c| i.see(c, &mut String::new()));
        i.physical()
    };
    assert_eq!(kinds(&["1", "", "2"]), Kind::Int);
    assert_eq!(kinds(&["1", "0.5"]), Kind::Float);
    assert_eq!(kinds(&["", ""]), Kind::Float);
    assert_eq!(kinds(&["1e-7"]), Kind::Text, "not how Rust writes 1e-7");
    assert_eq!(kinds(&["01"]), Kind::Text);
    assert_eq!(kinds(&["9007199254740993", "0.5"]), Kind::Text);
    assert_eq!(kinds(&["0.5", "9007199254740993"]), Kind::Text);
    assert_eq!(kinds(&["ok", "1"]), Kind::Text);
    assert_eq!(kinds(&["0", "-7", "12"]), Kind::Int);
    assert_eq!(
        kinds(&["-0"]),
        Kind::Float,
        "-0 is a float's text, not an int's"
    );
    assert_eq!(kinds(&["+5"]), Kind::Text);
    assert_eq!(
        kinds(&["99999999999999999999"]),
        Kind::Text,
        "past i64, and not an f64's text"
    );
}

#[test]
fn many_row_groups_and_an_empty_table() {
    let mut text = String::from("id,x\n");
    for i in 0..(ROW_GROUP + 10) {
        text.push_str(&format!("{i},{}\n", i as f64 / 7.0));
    }
    let (rows, _) = roundtrip(&text);
    assert_eq!(rows.len(), ROW_GROUP + 10);
    assert_eq!(
        rows[ROW_GROUP + 3][1],
        format!("{}", (ROW_GROUP + 3) as f64 / 7.0)
    );
    let (rows, header) = roundtrip("id,x\n");
    assert!(rows.is_empty());
    assert_eq!(header, ["id", "x"]);
}

#[test]
fn formats_by_name() {
    assert_eq!(Format::parse("parquet"), Ok(Format::Parquet));
    assert!(Format::parse("xlsx")
        .unwrap_err()
        .contains("csv or parquet"));
    assert_eq!(Format::Csv.file(), "results.csv");
}

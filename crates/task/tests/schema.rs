//! The JSON Schema: shipped as generated, accepts the shipped tasks, rejects what it can.
use std::path::Path;
use wbhold_task::{TaskError, check_schema, schema::json_schema_text};

fn repo() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

#[test]
fn the_shipped_schema_is_the_generated_one() {
    let path = repo().join("schemas/task.schema.json");
    let shipped = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        shipped == json_schema_text(),
        "{} is stale: regenerate it with `wbhold schema --out schemas/task.schema.json`",
        path.display()
    );
}

#[test]
fn every_shipped_task_validates() {
    let mut n = 0;
    for entry in std::fs::read_dir(repo().join("tasks")).expect("tasks/") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "toml") {
            let src = std::fs::read_to_string(&path).expect("read");
            check_schema(&src, &path).unwrap_or_else(|e| panic!("{e}"));
            n += 1;
        }
    }
    assert!(n >= 5, "{n} tasks");
}

#[test]
fn the_schema_rejects_unknown_keys_kinds_and_missing_required_keys() {
    let head = "[task]\nname = \"t\"\n";
    for (src, at) in [
        (
            format!("{head}[[steps]]\nkind = \"hold\"\nduration = 1\nspeed = 2\n"),
            "/steps/0",
        ),
        (format!("{head}[[steps]]\nkind = \"fly\"\n"), "/steps/0"),
        (format!("{head}[[steps]]\nkind = \"hold\"\n"), "/steps/0"),
        (
            format!("{head}[[steps]]\nkind = \"walk\"\nvx = \"fast\"\nduration = 1\n"),
            "/steps/0",
        ),
        (
            format!("{head}colour = 1\n[[steps]]\nkind = \"stand\"\nduration = 1\n"),
            "",
        ),
        (
            "[[steps]]\nkind = \"stand\"\nduration = 1\n".to_string(),
            "",
        ),
    ] {
        match check_schema(&src, Path::new("bad.toml")) {
            Err(TaskError::Schema {
                at: got, message, ..
            }) => {
                assert!(got.starts_with(at), "at {got:?} (want {at:?}) for:\n{src}");
                assert!(!message.is_empty());
            }
            other => panic!("expected a schema error, got {other:?} for:\n{src}"),
        }
    }
}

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
    // (source, the JSON pointer the error must name exactly, a fragment its message must have)
    let cases = [
        (
            format!("{head}[[steps]]\nkind = \"hold\"\nduration = 1\nspeed = 2\n"),
            "/steps/0",
            "\"speed\":2",
        ),
        (
            format!("{head}[[steps]]\nkind = \"fly\"\n"),
            "/steps/0",
            "\"kind\":\"fly\"",
        ),
        (
            format!("{head}[[steps]]\nkind = \"hold\"\n"),
            "/steps/0",
            "{\"kind\":\"hold\"}",
        ),
        (
            format!("{head}[[steps]]\nkind = \"walk\"\nvx = \"fast\"\nduration = 1\n"),
            "/steps/0",
            "\"vx\":\"fast\"",
        ),
        // A key after `[task]` belongs to the task table, not to the root.
        (
            format!("{head}colour = 1\n[[steps]]\nkind = \"stand\"\nduration = 1\n"),
            "/task",
            "'colour' was unexpected",
        ),
        // Before any header it is a root key: the root's pointer is the empty string.
        (
            format!("colour = 1\n{head}[[steps]]\nkind = \"stand\"\nduration = 1\n"),
            "",
            "'colour' was unexpected",
        ),
        (
            "[[steps]]\nkind = \"stand\"\nduration = 1\n".to_string(),
            "",
            "\"task\" is a required property",
        ),
    ];
    let mut wrong = Vec::new();
    for (src, at, fragment) in &cases {
        match check_schema(src, Path::new("bad.toml")) {
            Err(TaskError::Schema {
                at: got, message, ..
            }) => {
                if got != *at || !message.contains(fragment) {
                    wrong.push(format!(
                        "at {got:?} (want {at:?}), message {message:?} (want {fragment:?}) for:\n{src}"
                    ));
                }
            }
            other => wrong.push(format!(
                "expected a schema error, got {other:?} for:\n{src}"
            )),
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

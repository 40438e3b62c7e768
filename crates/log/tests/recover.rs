//! `wbhold_log::recover`: a log cut short is rewritten up to its last complete chunk.
mod common;

use wbhold_log::{LogError, McapLogger, recover};

/// Enough snapshots for several 1 MiB chunks.
const SNAPSHOTS: usize = 30_000;

/// Every message of `bytes` in file order: (topic, log_time, data), read strictly.
fn strict_messages(bytes: &[u8]) -> Vec<(String, u64, Vec<u8>)> {
    mcap::MessageStream::new(bytes)
        .expect("message stream")
        .map(|m| {
            let m = m.expect("message");
            (m.channel.topic.clone(), m.log_time, m.data.into_owned())
        })
        .collect()
}

fn long_run(name: &str) -> (std::path::PathBuf, Vec<u8>) {
    let path = common::tmp_path(name);
    let mut logger = McapLogger::create(&path, common::setup()).expect("create");
    common::log_run(&mut logger, SNAPSHOTS, true);
    logger.finish().expect("finish");
    let bytes = std::fs::read(&path).expect("read");
    (path, bytes)
}

#[test]
fn a_complete_log_is_copied_message_for_message() {
    let (path, bytes) = long_run("recover-complete.mcap");
    let out = common::tmp_path("recover-complete-out.mcap");
    let r = recover(&path, &out).expect("recover");
    assert!(r.complete && r.stopped.is_none(), "{r:?}");
    let original = strict_messages(&bytes);
    let copied = strict_messages(&std::fs::read(&out).expect("read"));
    assert_eq!(r.messages as usize, original.len());
    assert_eq!(copied, original);
    assert_eq!(r.channels, common::TOPICS.len());
    assert_eq!(r.metadata, 1, "the run's \"wbhold\" metadata record");
}

#[test]
fn a_cut_log_is_recovered_up_to_its_last_complete_chunk() {
    let (_, bytes) = long_run("recover-source.mcap");
    let summary = mcap::Summary::read(&bytes)
        .expect("summary")
        .expect("present");
    assert!(
        summary.chunk_indexes.len() >= 4,
        "{} chunks",
        summary.chunk_indexes.len()
    );
    let original = strict_messages(&bytes);
    for cut_at in [0.35, 0.6, 0.9] {
        let cut = (bytes.len() as f64 * cut_at) as usize;
        let cut_path = common::tmp_path(&format!("recover-cut-{cut_at}.mcap"));
        std::fs::write(&cut_path, &bytes[..cut]).expect("write");
        // A strict reader gives up on the cut file.
        assert!(
            mcap::MessageStream::new(&bytes[..cut])
                .map(|s| s.collect::<Result<Vec<_>, _>>().is_err())
                .unwrap_or(true),
            "a cut at {cut_at} reads as a complete file"
        );

        let out = common::tmp_path(&format!("recover-cut-{cut_at}-out.mcap"));
        let r = recover(&cut_path, &out).expect("recover");
        assert!(!r.complete, "{r:?}");
        assert!(r.stopped.is_some(), "{r:?}");
        let out_bytes = std::fs::read(&out).expect("read");
        let copied = strict_messages(&out_bytes);
        assert!(
            mcap::Summary::read(&out_bytes).expect("summary").is_some(),
            "the recovered file has a summary"
        );
        // A prefix of the original, in order, holding every chunk that ends before the cut.
        assert_eq!(copied[..], original[..copied.len()], "cut at {cut_at}");
        let last_whole = summary
            .chunk_indexes
            .iter()
            .filter(|c| (c.chunk_start_offset + c.chunk_length) as usize <= cut)
            .map(|c| c.message_end_time)
            .max()
            .expect("a whole chunk before the cut");
        assert!(
            r.last_ns.expect("messages") >= last_whole,
            "cut at {cut_at}: recovered up to {:?}, a whole chunk ends at {last_whole}",
            r.last_ns
        );
        assert_eq!(r.messages as usize, copied.len());
        assert!(copied.len() < original.len());
    }
}

#[test]
fn a_damaged_chunk_ends_the_recovery_before_it() {
    let (_, bytes) = long_run("recover-damaged-source.mcap");
    let summary = mcap::Summary::read(&bytes)
        .expect("summary")
        .expect("present");
    let chunk = &summary.chunk_indexes[2];
    let mut damaged = bytes.clone();
    damaged[(chunk.chunk_start_offset + chunk.chunk_length / 2) as usize] ^= 0x55;
    let damaged_path = common::tmp_path("recover-damaged.mcap");
    std::fs::write(&damaged_path, &damaged).expect("write");
    let out = common::tmp_path("recover-damaged-out.mcap");
    let r = recover(&damaged_path, &out).expect("recover");
    // zstd or the chunk CRC finds the damage, whichever looks first.
    let stopped = r.stopped.clone().expect("stopped at the damage");
    let s = stopped.to_lowercase();
    assert!(s.contains("crc") || s.contains("corrupt"), "{stopped}");
    assert!(
        r.last_ns.expect("messages") <= chunk.message_start_time,
        "{r:?}"
    );
    let copied = strict_messages(&std::fs::read(&out).expect("read"));
    assert_eq!(copied[..], strict_messages(&bytes)[..copied.len()]);
}

#[test]
fn what_is_not_mcap_or_the_same_file_is_refused() {
    let text = common::tmp_path("recover-not-mcap.txt");
    std::fs::write(&text, "time,x\n0,1\n").expect("write");
    let err = recover(&text, &common::tmp_path("recover-not-mcap-out.mcap")).expect_err("text");
    assert!(matches!(err, LogError::NotMcap { .. }), "{err:?}");
    assert!(err.to_string().contains("is not an MCAP file"), "{err}");

    let (path, _) = long_run("recover-self.mcap");
    let before = std::fs::read(&path).expect("read");
    let err = recover(&path, &path).expect_err("into itself");
    assert!(matches!(err, LogError::RecoverIntoItself { .. }), "{err:?}");
    assert!(err.to_string().contains("into itself"), "{err}");
    assert_eq!(
        std::fs::read(&path).expect("read"),
        before,
        "the input is untouched"
    );

    let missing = common::tmp_path("recover-missing.mcap");
    let err =
        recover(&missing, &common::tmp_path("recover-missing-out.mcap")).expect_err("missing");
    assert!(matches!(err, LogError::Io { .. }), "{err:?}");
}

//! `apsis data update` against a local HTTP server on 127.0.0.1 (never the internet):
//! good files are verified and replace the old ones atomically with the old copy kept;
//! a corrupt download is refused and the current file is left as it was; an
//! unreachable server is a clear error; `--from DIR` takes files brought by hand.

use std::io::{BufRead, BufReader, Write};
use std::net::TcpListener;
use std::path::Path;

use apsis::data::store::DataKind;
use apsis::data::update::{update, UpdateSource};

/// 2026-12-17, the day these files were bundled: both cover it.
const TODAY_MJD_UTC: f64 = 61_391.0;

fn bundled(kind: DataKind) -> Vec<u8> {
    std::fs::read(kind.bundled()).unwrap()
}

/// Serves `files` (name, body) over HTTP/1.1 until the test ends; 404 for other paths.
fn serve(files: Vec<(&'static str, Vec<u8>)>) -> String {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let base = format!("http://{}", listener.local_addr().unwrap());
    std::thread::spawn(move || {
        for stream in listener.incoming() {
            let Ok(mut stream) = stream else { continue };
            let mut reader = BufReader::new(stream.try_clone().unwrap());
            let mut request = String::new();
            if reader.read_line(&mut request).is_err() {
                continue;
            }
            // Drain the headers.
            let mut line = String::new();
            while reader.read_line(&mut line).map(|n| n > 2).unwrap_or(false) {
                line.clear();
            }
            let path = request.split_whitespace().nth(1).unwrap_or("/").to_string();
            let body = files
                .iter()
                .find(|(name, _)| path == format!("/{name}"))
                .map(|(_, b)| b.clone());
            let (status, body) = match body {
                Some(b) => ("200 OK", b),
                None => ("404 Not Found", b"not found".to_vec()),
            };
            let head = format!(
                "HTTP/1.1 {status}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
                body.len()
            );
            let _ = stream.write_all(head.as_bytes());
            let _ = stream.write_all(&body);
        }
    });
    base
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap()
}

#[test]
fn good_download_replaces_atomically_and_keeps_the_old_copy() {
    let dir = tempfile::tempdir().unwrap();
    let old_sw = b"old space weather".to_vec();
    std::fs::write(dir.path().join("SW-All.csv"), &old_sw).unwrap();
    let base = serve(vec![
        ("finals2000A.all", bundled(DataKind::EopFinals)),
        ("SW-All.csv", bundled(DataKind::SpaceWeather)),
    ]);
    let done = update(dir.path(), &UpdateSource::Mirror(base), TODAY_MJD_UTC).unwrap();
    assert_eq!(done.len(), 2);
    assert_eq!(
        read(&dir.path().join("finals2000A.all")),
        bundled(DataKind::EopFinals)
    );
    assert_eq!(
        read(&dir.path().join("SW-All.csv")),
        bundled(DataKind::SpaceWeather)
    );
    assert_eq!(read(&dir.path().join("SW-All.csv.old")), old_sw);
    assert_eq!(done[0].last_day, "2027-11-12");
    assert_eq!(done[1].last_day, "2041-10-01");
    assert!(done[0].previous.is_none());
    assert!(!dir.path().join("SW-All.csv.download").exists());
}

#[test]
fn corrupt_download_is_refused_and_the_old_file_kept() {
    let dir = tempfile::tempdir().unwrap();
    let good_sw = bundled(DataKind::SpaceWeather);
    std::fs::write(dir.path().join("SW-All.csv"), &good_sw).unwrap();
    // A transfer cut in the middle of a row, and a file that parses but ends too early.
    let cut = bundled(DataKind::SpaceWeather)[..100_000].to_vec();
    let base = serve(vec![
        ("finals2000A.all", bundled(DataKind::EopFinals)),
        ("SW-All.csv", cut),
    ]);
    let err = update(dir.path(), &UpdateSource::Mirror(base), TODAY_MJD_UTC).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("SW-All.csv") && msg.contains("refused"),
        "{msg}"
    );
    assert_eq!(apsis::cli::exit_code_for(&err), 2);
    assert_eq!(read(&dir.path().join("SW-All.csv")), good_sw);
    assert!(!dir.path().join("SW-All.csv.old").exists());
    assert!(!dir.path().join("SW-All.csv.download").exists());

    let html = b"<html><body>Service unavailable</body></html>".to_vec();
    let base = serve(vec![
        ("finals2000A.all", html),
        ("SW-All.csv", good_sw.clone()),
    ]);
    let err = update(dir.path(), &UpdateSource::Mirror(base), TODAY_MJD_UTC).unwrap_err();
    assert!(err.to_string().contains("finals2000A.all"), "{err}");
    // The finals file the first call installed is untouched.
    assert_eq!(
        read(&dir.path().join("finals2000A.all")),
        bundled(DataKind::EopFinals)
    );
    assert!(!dir.path().join("finals2000A.all.old").exists());

    // Parses, but does not reach today.
    let stale: String = String::from_utf8(bundled(DataKind::EopFinals))
        .unwrap()
        .lines()
        .take(1000)
        .map(|l| format!("{l}\n"))
        .collect();
    let base = serve(vec![("finals2000A.all", stale.into_bytes())]);
    let err = update(dir.path(), &UpdateSource::Mirror(base), TODAY_MJD_UTC).unwrap_err();
    assert!(err.to_string().contains("before today"), "{err}");
}

#[test]
fn offline_and_missing_files_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    // A port with nothing listening: bind, read the port, drop the listener.
    let port = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let err = update(
        dir.path(),
        &UpdateSource::Mirror(format!("http://127.0.0.1:{port}")),
        TODAY_MJD_UTC,
    )
    .unwrap_err();
    assert!(err.to_string().contains("offline?"), "{err}");
    assert!(err.to_string().contains("--from DIR"), "{err}");
    let base = serve(vec![]);
    let err = update(dir.path(), &UpdateSource::Mirror(base), TODAY_MJD_UTC).unwrap_err();
    assert!(err.to_string().contains("404"), "{err}");
}

#[test]
fn from_folder_brought_by_hand() {
    let src = tempfile::tempdir().unwrap();
    std::fs::write(
        src.path().join("finals2000A.all"),
        bundled(DataKind::EopFinals),
    )
    .unwrap();
    std::fs::write(
        src.path().join("SW-All.csv"),
        bundled(DataKind::SpaceWeather),
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let done = update(
        dir.path(),
        &UpdateSource::Folder(src.path().to_path_buf()),
        TODAY_MJD_UTC,
    )
    .unwrap();
    assert_eq!(done.len(), 2);
    assert_eq!(
        read(&dir.path().join("SW-All.csv")),
        bundled(DataKind::SpaceWeather)
    );
}

//! The live Foxglove server (feature `live`): a WebSocket client with the subprotocol
//! `foxglove.sdk.v1` receives the server's info and its channels, subscribes to the scene and
//! gets the same bytes the MCAP file holds; a busy port is an error naming the URL.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use foxglove::Decode;
use foxglove::schemas::SceneUpdate;
use futures_util::{SinkExt, StreamExt};
use hooke_core::{ClothSpec, IntegratorConfig, ModelBuilder, Simulation};
use hooke_record::{Compression, Draw, Error, LiveSink, Recorder, read};
use serde_json::Value;
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;

/// An 8 x 8 cloth pinned along its first row, stepped by symplectic Euler.
fn cloth() -> Simulation {
    let mut b = ModelBuilder::new();
    b.add_cloth(&ClothSpec { rows: 8, cols: 8, ..Default::default() }).unwrap();
    for i in 0..8 {
        b.fix(i).unwrap();
    }
    Simulation::new(b.build().unwrap(), IntegratorConfig::SymplecticEuler, 1e-3).unwrap()
}

/// A fresh path in the system's temporary folder.
fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hooke-live-tests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// What the client saw: the server info, the advertised channels, the subprotocol the
/// server chose, and the first scene message (its log time and payload).
struct Seen {
    info: Value,
    channels: Vec<Value>,
    protocol: String,
    scene: (u64, Vec<u8>),
    times: usize,
}

/// Connects to `url` with `protocol`, subscribes to `/hooke/scene` and waits for a message of it
/// and a time broadcast.
async fn client(url: &str, protocol: &str) -> Result<Seen, String> {
    let mut request = url.into_client_request().map_err(|e| e.to_string())?;
    request.headers_mut().insert("Sec-WebSocket-Protocol", protocol.parse().unwrap());
    let (mut ws, response) = tokio_tungstenite::connect_async(request).await.map_err(|e| e.to_string())?;
    let protocol = response.headers()["Sec-WebSocket-Protocol"].to_str().unwrap().to_string();
    let (mut info, mut channels, mut times) = (Value::Null, Vec::new(), 0);
    let mut scene: Option<(u64, Vec<u8>)> = None;
    while let Some(m) = ws.next().await {
        match m.map_err(|e| e.to_string())? {
            Message::Text(text) => {
                let v: Value = serde_json::from_str(&text).unwrap();
                match v["op"].as_str().unwrap() {
                    "serverInfo" => info = v,
                    "advertise" => {
                        channels.extend(v["channels"].as_array().unwrap().iter().cloned());
                        let scene = channels.iter().find(|c| c["topic"] == "/hooke/scene").unwrap();
                        let subscribe = serde_json::json!({
                            "op": "subscribe",
                            "subscriptions": [{"id": 7, "channelId": scene["id"]}],
                        });
                        ws.send(Message::Text(subscribe.to_string().into())).await.unwrap();
                    }
                    _ => {}
                }
            }
            Message::Binary(b) => match b[0] {
                // messageData: opcode, subscription id (u32), log time (u64), payload
                1 => {
                    assert_eq!(u32::from_le_bytes(b[1..5].try_into().unwrap()), 7);
                    let log_time = u64::from_le_bytes(b[5..13].try_into().unwrap());
                    scene.get_or_insert((log_time, b[13..].to_vec()));
                }
                2 => times += 1, // time
                op => return Err(format!("unexpected binary opcode {op}")),
            },
            _ => {}
        }
        // a client that joins between a frame's time broadcast and its scene message sees the
        // scene first: wait for the next frame's time too
        if let (Some(scene), true) = (&scene, times >= 1) {
            return Ok(Seen { info, channels, protocol, scene: scene.clone(), times });
        }
    }
    Err("the server closed the connection".into())
}

/// Runs [`client`] on a runtime of its own (the server's calls block, so the test is not async).
fn connect(url: &str, protocol: &str) -> Result<Seen, String> {
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
    rt.block_on(async { tokio::time::timeout(Duration::from_secs(30), client(url, protocol)).await })
        .unwrap_or_else(|_| Err("timed out".into()))
}

#[test]
fn a_client_gets_the_channels_and_the_files_scene_bytes() {
    let live = LiveSink::start("127.0.0.1", 0).unwrap();
    let port = live.port();
    assert_ne!(port, 0);
    let url = live.url().to_string();
    assert_eq!(url, format!("ws://127.0.0.1:{port}"));
    let path = temp("live.mcap");
    let mut sim = cloth();
    let mut rec = Recorder::live(&sim, Draw::DEFAULT, live, Some((&path, Compression::None))).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let logger = {
        let stop = stop.clone();
        std::thread::spawn(move || {
            for _ in 0..3000 {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                for _ in 0..5 {
                    sim.step().unwrap();
                }
                rec.log(&mut sim, true).unwrap();
                std::thread::sleep(Duration::from_millis(5));
            }
            rec.finish().unwrap();
        })
    };
    let seen = connect(&url, "foxglove.sdk.v1");
    stop.store(true, Ordering::Relaxed);
    logger.join().unwrap();
    let seen = seen.unwrap();

    assert_eq!(seen.protocol, "foxglove.sdk.v1");
    assert_eq!(seen.info["name"], "hooke");
    assert!(seen.info["capabilities"].as_array().unwrap().iter().any(|c| c == "time"), "{}", seen.info);
    assert!(seen.times >= 1, "the server broadcasts the simulated time");
    let mut topics: Vec<&str> = seen.channels.iter().map(|c| c["topic"].as_str().unwrap()).collect();
    topics.sort_unstable();
    assert_eq!(topics, ["/hooke/energy", "/hooke/particles", "/hooke/scene", "/tf"]);
    let scene = seen.channels.iter().find(|c| c["topic"] == "/hooke/scene").unwrap();
    assert_eq!(scene["schemaName"], "foxglove.SceneUpdate");
    assert_eq!(scene["encoding"], "protobuf");

    // the same bytes as the file's scene update at that time
    let (log_time, data) = seen.scene;
    let bytes = std::fs::read(&path).unwrap();
    let in_file = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .find(|m| m.channel.topic == "/hooke/scene" && m.log_time == log_time)
        .expect("the file has the scene update the client got");
    assert_eq!(&in_file.data[..], &data[..]);

    // the cloth's triangle list, whose points are the particles at that time
    let update = SceneUpdate::decode(&data[..]).unwrap();
    assert_eq!(update.entities.len(), 1);
    let tris = &update.entities[0].triangles;
    assert_eq!(tris.len(), 1);
    assert_eq!(tris[0].points.len(), 64);
    let r = read(&path).unwrap();
    let k = r.times.iter().position(|&t| (t * 1e9).round() as u64 == log_time).unwrap();
    let (p, x) = (&tris[0].points[63], &r.positions[k][63 * 3..64 * 3]);
    assert_eq!([p.x, p.y, p.z], [x[0], x[1], x[2]]);
}

#[test]
fn a_busy_port_is_an_io_error_and_stop_frees_it() {
    let mut first = LiveSink::start("127.0.0.1", 0).unwrap();
    let port = first.port();
    match LiveSink::start("127.0.0.1", port) {
        Err(Error::Io { path, source }) => {
            assert_eq!(path, PathBuf::from(format!("ws://127.0.0.1:{port}")));
            assert_eq!(source.kind(), std::io::ErrorKind::AddrInUse);
        }
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("a second server on port {port}"),
    }
    first.stop();
    assert!(!first.is_running());
    // the runtime drops the listener moments after stop() returns
    let mut again = LiveSink::start("127.0.0.1", port);
    for _ in 0..200 {
        if again.is_ok() {
            break;
        }
        std::thread::sleep(Duration::from_millis(10));
        again = LiveSink::start("127.0.0.1", port);
    }
    let again = again.unwrap();
    assert_eq!(again.port(), port);
    assert!(matches!(LiveSink::start("", 0), Err(Error::Argument(_))));
}

#[test]
fn the_old_subprotocol_is_refused() {
    let sim = cloth();
    let live = LiveSink::start("127.0.0.1", 0).unwrap();
    let url = live.url().to_string();
    let mut rec = Recorder::live(&sim, Draw::DEFAULT, live, None).unwrap();
    let e = connect(&url, "foxglove.websocket.v1").err().expect("refused");
    assert!(e.contains("400"), "{e}");
    rec.finish().unwrap();
}

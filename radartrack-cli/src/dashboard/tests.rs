//! Unit tests: SSE framing, the hub's broadcast and backlog rules, slow-client dropping, and the
//! server over loopback with a raw HTTP client.

use std::io::{self, BufRead as _, BufReader, Read as _, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::{Arc, Mutex};
use std::thread;
use std::time::{Duration, Instant};

use super::hub::Hub;
use super::server::stream_events;
use super::sse::{self, SseStream};
use super::{Dashboard, DashboardInfo, DashboardOptions};

const IO_TIMEOUT: Duration = Duration::from_secs(10);

fn info() -> DashboardInfo {
    DashboardInfo {
        title: "unit test".into(),
        source: "synthetic events".into(),
        truth_available: true,
    }
}

fn loopback() -> SocketAddr {
    "127.0.0.1:0".parse().expect("loopback address")
}

/* ---- SSE framing ---- */

#[test]
fn frames_event_with_id_and_one_data_line() {
    assert_eq!(sse::frame(None, Some("r.7"), r#"{"frame":7}"#), "id: r.7\ndata: {\"frame\":7}\n\n");
}

#[test]
fn frames_named_event_without_id() {
    assert_eq!(sse::frame(Some("hello"), None, "{}"), "event: hello\ndata: {}\n\n");
}

#[test]
fn splits_every_kind_of_line_break_into_data_lines() {
    assert_eq!(
        sse::frame(None, None, "a\nb\r\nc\rd"),
        "data: a\ndata: b\ndata: c\ndata: d\n\n",
        "a line break in the payload must not end the message"
    );
    assert_eq!(sse::frame(None, None, "x\n"), "data: x\ndata: \n\n");
}

#[test]
fn strips_line_breaks_from_ids_and_names() {
    assert_eq!(
        sse::frame(Some("a\nb"), Some("1\r\ndata: forged"), "z"),
        "event: ab\nid: 1data: forged\ndata: z\n\n"
    );
}

#[test]
fn chunked_stream_frames_each_write_and_ends_with_last_chunk() {
    let mut stream = SseStream::start(Vec::new(), true).unwrap();
    stream.write("data: hi\n\n").unwrap();
    stream.write("").unwrap();
    stream.write(sse::KEEP_ALIVE).unwrap();
    let bytes = stream.finish().unwrap();
    let text = String::from_utf8(bytes).unwrap();
    let (head, body) = text.split_once("\r\n\r\n").unwrap();
    assert!(head.starts_with("HTTP/1.1 200 OK\r\n"), "{head}");
    assert!(head.contains("Transfer-Encoding: chunked"), "{head}");
    assert!(head.contains("Content-Type: text/event-stream"), "{head}");
    assert!(head.contains("Cache-Control: no-cache"), "{head}");
    assert_eq!(body, "a\r\ndata: hi\n\n\r\ne\r\n: keep-alive\n\n\r\n0\r\n\r\n");
}

#[test]
fn http10_stream_is_not_chunked() {
    let mut stream = SseStream::start(Vec::new(), false).unwrap();
    stream.write("data: hi\n\n").unwrap();
    let text = String::from_utf8(stream.finish().unwrap()).unwrap();
    assert!(text.starts_with("HTTP/1.0 200 OK\r\n"), "{text}");
    assert!(!text.contains("chunked"), "{text}");
    assert!(text.ends_with("\r\n\r\ndata: hi\n\n"), "{text}");
}

/* ---- hub ---- */

fn seqs(events: &[Arc<super::hub::Event>]) -> Vec<u64> {
    events.iter().map(|e| e.seq).collect()
}

#[test]
fn publishing_without_clients_keeps_only_the_newest_backlog() {
    let mut hub = Hub::new("run".into(), 3, 8);
    for frame_idx in 0..5 {
        hub.publish(&format!(r#"{{"frame":{frame_idx}}}"#));
    }
    assert_eq!(hub.backlog_count(), 3);
    assert_eq!(hub.counters().events_published, 5);
    let subscription = hub.subscribe(None);
    assert_eq!(seqs(&subscription.backlog), [3, 4, 5]);
    assert_eq!(&*subscription.backlog[0].framed, "id: run.3\ndata: {\"frame\":2}\n\n");
}

#[test]
fn new_client_gets_backlog_then_live_events_in_order() {
    let mut hub = Hub::new("run".into(), 10, 8);
    hub.publish("a");
    hub.publish("b");
    let subscription = hub.subscribe(None);
    hub.publish("c");
    assert_eq!(seqs(&subscription.backlog), [1, 2]);
    let live = subscription.events.try_recv().unwrap();
    assert_eq!(live.seq, 3);
    assert_eq!(&*live.framed, "id: run.3\ndata: c\n\n");
    assert!(subscription.events.try_recv().is_err(), "nothing but the live event is queued");
}

#[test]
fn reconnecting_client_resumes_after_its_last_event_id() {
    let mut hub = Hub::new("run".into(), 10, 8);
    for _ in 0..6 {
        hub.publish("x");
    }
    assert_eq!(seqs(&hub.subscribe(Some("run.4")).backlog), [5, 6]);
    assert_eq!(seqs(&hub.subscribe(Some(" run.6 ")).backlog), Vec::<u64>::new());
}

#[test]
fn client_of_another_run_or_with_a_bad_id_gets_the_whole_backlog() {
    let mut hub = Hub::new("run-b".into(), 3, 8);
    for _ in 0..4 {
        hub.publish("x");
    }
    for id in ["run-a.2", "garbage", "run-b.", "run-b.x", ""] {
        assert_eq!(seqs(&hub.subscribe(Some(id)).backlog), [2, 3, 4], "Last-Event-ID {id:?}");
    }
}

#[test]
fn slow_client_is_dropped_and_counted_while_others_keep_receiving() {
    let mut hub = Hub::new("run".into(), 0, 2);
    let stalled = hub.subscribe(None);
    let reader = hub.subscribe(None);
    let mut received = Vec::new();
    for _ in 0..5 {
        hub.publish("x");
        received.push(reader.events.try_recv().unwrap().seq);
    }
    assert_eq!(received, [1, 2, 3, 4, 5]);
    assert_eq!(hub.counters().dropped_slow, 1);
    assert_eq!(hub.client_count(), 1);
    // The stalled client still holds what fitted in its queue, then sees the disconnection.
    assert_eq!(stalled.events.try_recv().unwrap().seq, 1);
    assert_eq!(stalled.events.try_recv().unwrap().seq, 2);
    assert!(matches!(stalled.events.try_recv(), Err(std::sync::mpsc::TryRecvError::Disconnected)));
}

#[test]
fn departed_client_is_forgotten_at_the_next_publish() {
    let mut hub = Hub::new("run".into(), 4, 4);
    drop(hub.subscribe(None));
    assert_eq!(hub.client_count(), 1);
    hub.publish("x");
    assert_eq!(hub.client_count(), 0);
    assert_eq!(hub.counters().departed, 1);
    assert_eq!(hub.counters().dropped_slow, 0);
}

#[test]
fn close_all_ends_every_queue() {
    let mut hub = Hub::new("run".into(), 4, 4);
    let a = hub.subscribe(None);
    let b = hub.subscribe(None);
    hub.close_all();
    for subscription in [a, b] {
        assert!(matches!(
            subscription.events.try_recv(),
            Err(std::sync::mpsc::TryRecvError::Disconnected)
        ));
    }
}

/* ---- the stream writer, without a network ---- */

/// A writer the test can read while the stream thread writes.
#[derive(Clone, Default)]
struct SharedBuf(Arc<Mutex<Vec<u8>>>);

impl Write for SharedBuf {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(buf);
        Ok(buf.len())
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl SharedBuf {
    fn text(&self) -> String {
        String::from_utf8_lossy(&self.0.lock().unwrap()).into_owned()
    }
}

fn wait_until(what: &str, mut done: impl FnMut() -> bool) {
    let deadline = Instant::now() + IO_TIMEOUT;
    while !done() {
        assert!(Instant::now() < deadline, "timed out waiting until {what}");
        thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn stream_sends_hello_backlog_live_events_and_keep_alives_then_ends() {
    let mut hub = Hub::new("run".into(), 10, 8);
    hub.publish("one");
    let subscription = hub.subscribe(None);
    let options = DashboardOptions {
        keep_alive_interval: Duration::from_millis(20),
        retry_ms: 1500,
        ..DashboardOptions::default()
    };
    let out = SharedBuf::default();
    let writer = {
        let out = out.clone();
        thread::spawn(move || stream_events(out, true, &subscription, "run", &options))
    };
    wait_until("the backlog is written", || out.text().contains("data: one"));
    hub.publish("two");
    wait_until("the live event is written", || out.text().contains("data: two"));
    wait_until("a keep-alive is written", || out.text().contains(": keep-alive"));
    hub.close_all();
    writer.join().unwrap();
    let text = out.text();
    let order = [
        "retry: 1500\n",
        "event: hello\ndata: {\"run_id\":\"run\"}\n\n",
        "id: run.1\ndata: one\n\n",
        "id: run.2\ndata: two\n\n",
    ];
    let positions: Vec<usize> = order.iter().map(|part| text.find(part).unwrap()).collect();
    assert!(positions.windows(2).all(|w| w[0] < w[1]), "out of order: {text:?}");
    assert!(text.ends_with("\r\n0\r\n\r\n"), "the response must end with the last chunk: {text:?}");
}

/// Fails every write after the first `budget` bytes, like a peer that has gone away.
struct FailingWriter {
    budget: usize,
}

impl Write for FailingWriter {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        if buf.len() > self.budget {
            return Err(io::Error::from(io::ErrorKind::BrokenPipe));
        }
        self.budget -= buf.len();
        Ok(buf.len())
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

#[test]
fn stream_ends_when_the_peer_is_gone_and_the_hub_forgets_it() {
    let mut hub = Hub::new("run".into(), 10, 8);
    let subscription = hub.subscribe(None);
    let options = DashboardOptions::default();
    let writer = thread::spawn(move || {
        stream_events(FailingWriter { budget: 400 }, true, &subscription, "run", &options);
    });
    // The head and the hello fit in the budget; a 1 kB event does not.
    hub.publish(&"x".repeat(1000));
    writer.join().unwrap();
    hub.publish("after");
    assert_eq!(hub.client_count(), 0);
    assert_eq!(hub.counters().departed, 1);
}

/* ---- the server over loopback ---- */

/// Sends one `GET` with `Connection: close`; returns the status, the head and the body.
fn get(addr: SocketAddr, path: &str) -> (u16, String, Vec<u8>) {
    request(addr, "GET", path)
}

fn request(addr: SocketAddr, method: &str, path: &str) -> (u16, String, Vec<u8>) {
    let mut stream = TcpStream::connect(addr).unwrap();
    stream.set_read_timeout(Some(IO_TIMEOUT)).unwrap();
    write!(stream, "{method} {path} HTTP/1.1\r\nHost: test\r\nConnection: close\r\n\r\n").unwrap();
    let mut raw = Vec::new();
    stream.read_to_end(&mut raw).unwrap();
    let split_idx = raw.windows(4).position(|w| w == b"\r\n\r\n").expect("a complete head");
    let head = String::from_utf8(raw[..split_idx].to_vec()).unwrap();
    let status = head.split(' ').nth(1).and_then(|s| s.parse().ok()).expect("a status code");
    let body = &raw[split_idx + 4..];
    // tiny_http sends large bodies chunked.
    let body =
        if head.contains("Transfer-Encoding: chunked") { dechunk(body) } else { body.to_vec() };
    (status, head, body)
}

fn dechunk(mut raw: &[u8]) -> Vec<u8> {
    let mut body = Vec::new();
    loop {
        let line_end = raw.windows(2).position(|w| w == b"\r\n").expect("a chunk size line");
        let size_text = std::str::from_utf8(&raw[..line_end]).unwrap();
        let size = usize::from_str_radix(size_text.trim(), 16).expect("a chunk size");
        if size == 0 {
            return body;
        }
        body.extend_from_slice(&raw[line_end + 2..line_end + 2 + size]);
        raw = &raw[line_end + 2 + size + 2..];
    }
}

/// One parsed SSE message.
#[derive(Debug, Default, PartialEq, Eq)]
struct Message {
    event: Option<String>,
    id: Option<String>,
    data: String,
}

/// A raw event-stream client that decodes the chunked body.
struct SseClient {
    reader: BufReader<TcpStream>,
    text: String,
}

impl SseClient {
    fn connect(addr: SocketAddr, last_event_id: Option<&str>) -> (u16, Option<Self>) {
        let stream = TcpStream::connect(addr).unwrap();
        stream.set_read_timeout(Some(IO_TIMEOUT)).unwrap();
        let mut reader = BufReader::new(stream);
        let mut req =
            String::from("GET /events HTTP/1.1\r\nHost: test\r\nAccept: text/event-stream\r\n");
        if let Some(id) = last_event_id {
            req.push_str(&format!("Last-Event-ID: {id}\r\n"));
        }
        req.push_str("\r\n");
        reader.get_mut().write_all(req.as_bytes()).unwrap();
        let mut head = String::new();
        loop {
            let mut line = String::new();
            reader.read_line(&mut line).unwrap();
            if line == "\r\n" || line.is_empty() {
                break;
            }
            head.push_str(&line);
        }
        let status = head.split(' ').nth(1).and_then(|s| s.parse().ok()).expect("a status code");
        if status != 200 {
            return (status, None);
        }
        assert!(head.contains("text/event-stream"), "{head}");
        assert!(head.contains("Transfer-Encoding: chunked"), "{head}");
        (status, Some(Self { reader, text: String::new() }))
    }

    /// The next message (comments skipped), or `None` at the end of the response.
    fn next(&mut self) -> Option<Message> {
        loop {
            while let Some(end_idx) = self.text.find("\n\n") {
                let block: String = self.text.drain(..end_idx + 2).collect();
                let mut message = Message::default();
                let mut data_lines = Vec::new();
                for line in block.lines() {
                    if let Some(v) = line.strip_prefix("event: ") {
                        message.event = Some(v.to_owned());
                    } else if let Some(v) = line.strip_prefix("id: ") {
                        message.id = Some(v.to_owned());
                    } else if let Some(v) = line.strip_prefix("data: ") {
                        data_lines.push(v);
                    }
                }
                if !data_lines.is_empty() {
                    message.data = data_lines.join("\n");
                    return Some(message);
                }
            }
            let mut size_line = String::new();
            self.reader.read_line(&mut size_line).unwrap();
            let size = usize::from_str_radix(size_line.trim(), 16).expect("a chunk size");
            let mut chunk = vec![0; size + 2];
            self.reader.read_exact(&mut chunk).unwrap();
            if size == 0 {
                return None;
            }
            self.text.push_str(std::str::from_utf8(&chunk[..size]).unwrap());
        }
    }

    fn next_data(&mut self) -> Message {
        loop {
            let message = self.next().expect("the stream ended early");
            if message.event.is_none() {
                return message;
            }
        }
    }
}

#[test]
fn serves_page_plot_library_info_and_errors() {
    let dashboard = Dashboard::start(loopback(), info()).unwrap();
    let addr = dashboard.local_addr();
    assert_ne!(addr.port(), 0);
    assert_eq!(dashboard.url(), format!("http://{addr}/"));

    let (status, head, body) = get(addr, "/");
    assert_eq!(status, 200);
    assert!(head.contains("text/html"), "{head}");
    let page = String::from_utf8(body).unwrap();
    for needed in ["/uPlot.iife.min.js", "/dashboard.js", "speed-plot", "range-plot", "cloud-plot"]
    {
        assert!(page.contains(needed), "the page lacks {needed}");
    }
    let (status, _, body) = get(addr, "/uPlot.iife.min.js");
    assert_eq!(status, 200);
    assert!(body.starts_with(b"/*! https://github.com/leeoniya/uPlot (v1.6.32) */"));
    assert_eq!(get(addr, "/uPlot.min.css").0, 200);
    assert_eq!(get(addr, "/dashboard.js").0, 200);
    assert_eq!(get(addr, "/dashboard.css").0, 200);

    let (status, head, body) = get(addr, "/info?x=1");
    assert_eq!(status, 200);
    assert!(head.contains("application/json"), "{head}");
    let info: serde_json::Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(info["title"], "unit test");
    assert_eq!(info["source"], "synthetic events");
    assert_eq!(info["truth_available"], true);
    assert!(info["run_id"].as_str().is_some_and(|id| !id.is_empty()));

    assert_eq!(get(addr, "/nothing-here").0, 404);
    assert_eq!(request(addr, "POST", "/").0, 405);
    let (status, head, body) = request(addr, "HEAD", "/");
    assert_eq!(status, 200);
    assert!(body.is_empty(), "HEAD has no body");
    assert!(head.contains(&format!("Content-Length: {}", page.len())), "{head}");
}

#[test]
fn responses_tell_the_browser_to_close_the_connection_even_when_it_asks_to_keep_it() {
    // A kept-alive connection would be served by a tiny_http thread that outlives the dashboard.
    let dashboard = Dashboard::start(loopback(), info()).unwrap();
    let stream = TcpStream::connect(dashboard.local_addr()).unwrap();
    stream.set_read_timeout(Some(IO_TIMEOUT)).unwrap();
    let mut reader = BufReader::new(stream);
    reader
        .get_mut()
        .write_all(b"GET /info HTTP/1.1\r\nHost: test\r\nConnection: keep-alive\r\n\r\n")
        .unwrap();
    let mut head = Vec::new();
    loop {
        let mut line = String::new();
        reader.read_line(&mut line).unwrap();
        if line == "\r\n" || line.is_empty() {
            break;
        }
        head.push(line.trim_end().to_owned());
    }
    assert_eq!(head[0], "HTTP/1.1 200 OK");
    assert!(head.iter().any(|h| h == "Connection: close"), "{head:?}");
    let length: usize = head
        .iter()
        .find_map(|h| h.strip_prefix("Content-Length: "))
        .and_then(|v| v.parse().ok())
        .expect("a Content-Length");
    let mut body = vec![0; length];
    reader.read_exact(&mut body).unwrap();
    let info: serde_json::Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(info["title"], "unit test");
}

#[test]
fn two_clients_at_once_get_backlog_and_live_events() {
    let dashboard = Dashboard::start(loopback(), info()).unwrap();
    dashboard.publish(r#"{"frame":0}"#);
    let (_, a) = SseClient::connect(dashboard.local_addr(), None);
    let (_, b) = SseClient::connect(dashboard.local_addr(), None);
    let (mut a, mut b) = (a.unwrap(), b.unwrap());
    for client in [&mut a, &mut b] {
        let hello = client.next().unwrap();
        assert_eq!(hello.event.as_deref(), Some("hello"));
        assert_eq!(client.next_data().data, r#"{"frame":0}"#);
    }
    wait_until("both streams are registered", || dashboard.stats().clients_connected == 2);
    dashboard.publish(r#"{"frame":1}"#);
    dashboard.publish(r#"{"frame":2}"#);
    for client in [&mut a, &mut b] {
        assert_eq!(client.next_data().data, r#"{"frame":1}"#);
        let second = client.next_data();
        assert_eq!(second.data, r#"{"frame":2}"#);
        assert!(second.id.is_some_and(|id| id.ends_with(".3")));
    }
    let stats = dashboard.stats();
    assert_eq!(stats.events_published, 3);
    assert_eq!(stats.clients_served, 2);
    assert_eq!(stats.clients_dropped_slow, 0);
}

#[test]
fn reconnect_with_last_event_id_resumes_without_gaps_or_repeats() {
    let dashboard = Dashboard::start(loopback(), info()).unwrap();
    for frame_idx in 0..3 {
        dashboard.publish(&format!(r#"{{"frame":{frame_idx}}}"#));
    }
    let (_, first) = SseClient::connect(dashboard.local_addr(), None);
    let mut first = first.unwrap();
    let mut last_id = None;
    for frame_idx in 0..3 {
        let message = first.next_data();
        assert_eq!(message.data, format!(r#"{{"frame":{frame_idx}}}"#));
        last_id = message.id;
    }
    drop(first);
    dashboard.publish(r#"{"frame":3}"#);
    let (_, again) = SseClient::connect(dashboard.local_addr(), last_id.as_deref());
    let mut again = again.unwrap();
    assert_eq!(again.next_data().data, r#"{"frame":3}"#);
}

#[test]
fn streams_beyond_max_clients_are_refused_with_503() {
    let options = DashboardOptions { max_clients: 1, ..DashboardOptions::default() };
    let dashboard = Dashboard::start_with(loopback(), info(), options).unwrap();
    let (status, _kept) = SseClient::connect(dashboard.local_addr(), None);
    assert_eq!(status, 200);
    let (status, refused) = SseClient::connect(dashboard.local_addr(), None);
    assert_eq!(status, 503);
    assert!(refused.is_none());
}

#[test]
fn stalled_browser_is_dropped_while_publish_and_other_browsers_go_on() {
    let options = DashboardOptions {
        backlog_len: 2,
        client_queue_len: 4,
        shutdown_grace: Duration::from_millis(200),
        ..DashboardOptions::default()
    };
    let dashboard = Dashboard::start_with(loopback(), info(), options).unwrap();
    // Connects and never reads: the socket buffers fill, then its queue, then it is dropped.
    let mut stalled = TcpStream::connect(dashboard.local_addr()).unwrap();
    stalled.write_all(b"GET /events HTTP/1.1\r\nHost: test\r\n\r\n").unwrap();
    wait_until("the stalled stream is registered", || dashboard.stats().clients_connected == 1);
    let big_event = format!(r#"{{"pad":"{}"}}"#, "x".repeat(64 * 1024));
    let mut published = 0;
    while dashboard.stats().clients_dropped_slow == 0 {
        assert!(published < 20_000, "a stalled client was never dropped");
        dashboard.publish(&big_event);
        published += 1;
        if published % 16 == 0 {
            thread::sleep(Duration::from_millis(1));
        }
    }
    // The dashboard keeps serving a reader that keeps up.
    let (_, reader) = SseClient::connect(dashboard.local_addr(), None);
    let mut reader = reader.unwrap();
    dashboard.publish(r#"{"frame":"after"}"#);
    let mut seen_after = false;
    for _ in 0..4 {
        if reader.next_data().data == r#"{"frame":"after"}"# {
            seen_after = true;
            break;
        }
    }
    assert!(seen_after);
    assert_eq!(dashboard.stats().clients_dropped_slow, 1);
    // Dropping returns even though the stalled writer may still be blocked in a write.
    drop(dashboard);
    drop(stalled);
}

#[test]
fn dropping_the_dashboard_ends_open_streams_and_frees_the_port() {
    let dashboard = Dashboard::start(loopback(), info()).unwrap();
    let addr = dashboard.local_addr();
    let (_, client) = SseClient::connect(addr, None);
    let mut client = client.unwrap();
    assert_eq!(client.next().unwrap().event.as_deref(), Some("hello"));
    drop(dashboard);
    assert_eq!(client.next(), None, "the stream must end with the last chunk");
    drop(client);
    let deadline = Instant::now() + IO_TIMEOUT;
    let again = loop {
        match Dashboard::start(addr, info()) {
            Ok(again) => break again,
            Err(error) => {
                assert!(Instant::now() < deadline, "port never freed: {error:#}");
                thread::sleep(Duration::from_millis(20));
            }
        }
    };
    assert_eq!(again.local_addr(), addr);
}

#[test]
fn an_hour_of_events_with_clients_coming_and_going_keeps_state_bounded_and_serving() {
    // One hour at 10 frames/s, published as fast as possible.
    const EVENTS: u64 = 36_000;
    let options = DashboardOptions { backlog_len: 300, ..DashboardOptions::default() };
    let dashboard = Dashboard::start_with(loopback(), info(), options).unwrap();
    let addr = dashboard.local_addr();
    let profile: Vec<f64> = (0..256).map(|bin| -60.0 + f64::from(bin % 17)).collect();
    for frame_idx in 0..EVENTS {
        let event =
            serde_json::json!({ "frame": frame_idx, "range_profile_db": profile }).to_string();
        dashboard.publish(&event);
        if frame_idx % 6_000 == 0 {
            // A browser connects, reads its first message and goes away.
            let (_, client) = SseClient::connect(addr, None);
            assert_eq!(client.unwrap().next().unwrap().event.as_deref(), Some("hello"));
        }
    }
    let stats = dashboard.stats();
    assert_eq!(stats.events_published, EVENTS);
    assert_eq!(stats.backlog_events, 300);
    assert_eq!(stats.clients_served, 6);
    let (status, _, body) = get(addr, "/status");
    assert_eq!(status, 200);
    let status: serde_json::Value = serde_json::from_slice(&body).unwrap();
    assert_eq!(status["events_published"], EVENTS);
    // Streams of departed browsers end; at most the ones not yet noticed remain registered.
    assert!(status["client_queues"].as_u64().unwrap() <= 1, "{status}");
    let (_, client) = SseClient::connect(addr, None);
    let mut client = client.unwrap();
    let first: serde_json::Value = serde_json::from_str(&client.next_data().data).unwrap();
    assert_eq!(first["frame"], EVENTS - 300);
}

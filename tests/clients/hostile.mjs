// Hostile and broken clients against a running segway-bridge, each kind in turn, while one
// well-behaved Foxglove client keeps reading: the bridge must refuse every one, go on serving
// the good client, and count what it refused (the C++ test compares its summary with the
// counts this script prints).
//
//   node hostile.mjs --url ws://127.0.0.1:PORT [--storm 300] [--out FILE]
// Exit 0: the good client was served throughout and every refusal came as it should.
import fs from "node:fs";
import http from "node:http";
import net from "node:net";
import WebSocket from "ws";

const args = { url: "", storm: 300, out: "" };
for (let i = 2; i < process.argv.length; ++i) {
  const a = process.argv[i], v = process.argv[i + 1];
  if (a === "--url") { args.url = v; ++i; }
  else if (a === "--storm") { args.storm = Number(v); ++i; }
  else if (a === "--out") { args.out = v; ++i; }
  else { console.error(`hostile: unknown argument ${a}`); process.exit(2); }
}
const u = new URL(args.url);
const host = u.hostname, port = Number(u.port);
const failures = [];
const sent = { malformed: 0, unknown_op: 0, unsupported_op: 0, unknown_channel: 0, binary: 0, oversized: 0,
               http_refused: 0, bad_requests: 0, storm: 0, stalled: 0 };
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

/// A client of the protocol: resolves once it has the channels.
function open(subprotocol = "foxglove.websocket.v1") {
  return new Promise((resolve, reject) => {
    const ws = new WebSocket(args.url, [subprotocol]);
    const c = { ws, channels: [], statuses: [], messages: 0, closed: false, closeCode: 0 };
    ws.on("message", (data, isBinary) => {
      if (isBinary) { if (data[0] === 1) ++c.messages; return; }
      const m = JSON.parse(data.toString());
      if (m.op === "advertise") { c.channels = m.channels; resolve(c); }
      if (m.op === "status") c.statuses.push(m.message);
    });
    ws.on("close", (code) => { c.closed = true; c.closeCode = code; });
    ws.on("error", reject);
  });
}

function httpGet(path, method = "GET") {
  // A raw request, so that the path reaches the server exactly as written (no normalisation).
  return new Promise((resolve) => {
    const s = net.connect(port, host, () => s.write(`${method} ${path} HTTP/1.1\r\nHost: ${host}\r\nConnection: close\r\n\r\n`));
    let text = "";
    s.on("data", (d) => { text += d.toString(); });
    s.on("close", () => resolve(Number((/^HTTP\/1\.1 (\d+)/.exec(text) || [])[1] || 0)));
    s.on("error", () => resolve(0));
  });
}

const good = await open();
const state = good.channels.find((c) => /segway\/state$/.test(c.topic));
if (!state) { console.error("hostile: no state channel advertised"); process.exit(1); }
good.ws.send(JSON.stringify({ op: "subscribe", subscriptions: [{ id: 1, channelId: state.id }] }));
await sleep(300);
const servedBefore = good.messages;

// 1. Text frames that are no operation, or not this server's.
const bad = await open();
const badJson = ["{not json", "[1,2,3]", "42", '{"op":7}', '{"op":"subscribe"}', '{"op":"subscribe","subscriptions":[{"id":-1,"channelId":1}]}'];
for (const t of badJson) { bad.ws.send(t); ++sent.malformed; }
bad.ws.send('{"op":"launchMissiles"}'); ++sent.unknown_op;
bad.ws.send('{"op":"advertise","channels":[{"id":1,"topic":"segway/command","encoding":"cdr","schemaName":"x"}]}'); ++sent.unsupported_op;
bad.ws.send('{"op":"setParameters","parameters":[]}'); ++sent.unsupported_op;
bad.ws.send('{"op":"subscribe","subscriptions":[{"id":9,"channelId":999}]}'); ++sent.unknown_channel;
// 2. A binary frame: what a client publishing on segway/command would send. Refused: nothing
// from a client reaches the loop.
bad.ws.send(Buffer.from([1, 2, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0])); ++sent.binary;
await sleep(300);
const expectedStatuses = sent.malformed + sent.unknown_op + sent.unsupported_op + sent.unknown_channel + sent.binary;
if (bad.statuses.length !== expectedStatuses)
  failures.push(`the bad client got ${bad.statuses.length} status replies, not ${expectedStatuses}: ${JSON.stringify(bad.statuses)}`);
if (bad.closed) failures.push("the bad client was closed for frames that only need refusing");
// 3. An oversized frame closes that client (1009), nobody else.
bad.ws.send(Buffer.alloc(200 * 1024, 0x7b).toString()); ++sent.oversized;
await sleep(300);
if (!bad.closed) failures.push("the oversized frame did not close its client");
else if (bad.closeCode !== 1009) failures.push(`the oversized frame closed its client with ${bad.closeCode}, not 1009`);

// 4. HTTP: paths other than the page, other methods, an upgrade without the protocol.
for (const p of ["/../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd", "/nope", "/index.html/../../etc/shadow"]) {
  const code = await httpGet(p);
  if (code !== 404) failures.push(`GET ${p} answered ${code}, not 404`);
  ++sent.http_refused;
}
{
  const code = await httpGet("/", "POST");
  if (code !== 405) failures.push(`POST / answered ${code}, not 405`);
  ++sent.http_refused;
}
{
  const page = await httpGet("/");
  if (page !== 200) failures.push(`GET / answered ${page}, not 200`);
}
await new Promise((resolve) => {
  const ws = new WebSocket(args.url, ["chat"]);
  ws.on("unexpected-response", (_req, res) => {
    if (res.statusCode !== 400) failures.push(`an upgrade offering only "chat" answered ${res.statusCode}, not 400`);
    resolve();
  });
  ws.on("open", () => { failures.push('an upgrade offering only "chat" was accepted'); ws.close(); resolve(); });
  ws.on("error", () => resolve());
});
++sent.bad_requests;

// 5. A storm of connects and disconnects.
const t0 = Date.now();
const storm = [];
for (let i = 0; i < args.storm; ++i) {
  storm.push(new Promise((resolve) => {
    const ws = new WebSocket(args.url, ["foxglove.websocket.v1"]);
    ws.on("open", () => { ws.terminate(); resolve(); });
    ws.on("error", () => resolve());
    ws.on("unexpected-response", () => resolve());
  }));
  if (i % 50 === 49) await Promise.all(storm.splice(0));
}
await Promise.all(storm);
sent.storm = args.storm;
const stormSeconds = (Date.now() - t0) / 1000;

// 6. A client that subscribes and stops reading: its frames are dropped at the bridge, and
// the bridge's memory does not grow for it.
const stalled = net.connect(port, host);
await new Promise((r) => stalled.on("connect", r));
const key = Buffer.from("segway-hostile!!").toString("base64");
stalled.write(`GET / HTTP/1.1\r\nHost: ${host}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: ${key}\r\n` +
              "Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n");
await sleep(200);
// A masked text frame: subscribe to the state channel 64 times over (64 frames a state: the
// socket's buffers fill within a second), then never read again.
const sub = Buffer.from(JSON.stringify({ op: "subscribe",
                                         subscriptions: Array.from({ length: 64 }, (_, i) => ({ id: i + 1, channelId: state.id })) }));
const mask = Buffer.from([1, 2, 3, 4]);
const hdr = sub.length < 126 ? Buffer.from([0x81, 0x80 | sub.length]) : Buffer.from([0x81, 0x80 | 126, sub.length >> 8, sub.length & 255]);
stalled.write(Buffer.concat([hdr, mask, Buffer.from(sub.map((b, i) => b ^ mask[i % 4]))]));
stalled.pause();
++sent.stalled;
await sleep(3000);

const servedAfter = good.messages;
if (servedAfter - servedBefore < 100) failures.push(`the good client got only ${servedAfter - servedBefore} states while the others were refused`);
if (good.closed) failures.push("the good client was closed");
const result = { sent, storm_seconds: stormSeconds, good_messages: servedAfter, failures };
console.log(JSON.stringify(result, null, 1));
if (args.out) fs.writeFileSync(args.out, JSON.stringify(result));
stalled.destroy();
good.ws.close();
process.exit(failures.length ? 1 : 0);

// A Foxglove WebSocket client of the field's own (FoxgloveClient of @foxglove/ws-protocol over
// `ws`), decoding every message with @foxglove/omgidl-serialization against the schema the
// server advertised. It subscribes to every channel, listens for --seconds, checks what the
// protocol promises, and writes what it decoded to --out (JSON) for the C++ test to compare
// with the plant's own telemetry.
//
//   node foxglove_client.mjs --url ws://127.0.0.1:8765 [--subprotocol foxglove.sdk.v1]
//        [--seconds 3] [--out FILE] [--expect-topic segway/state ...] [--unsubscribe-after S]
// --unsubscribe-after S unsubscribes from every channel but the state's at S seconds: from
// 0.5 s later nothing may arrive on those subscriptions, and the states must go on.
// Exit 0: every check held; 1: a check failed (printed); 2: bad arguments.
import fs from "node:fs";
import WebSocket from "ws";
import wsProtocol from "@foxglove/ws-protocol";
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageReader } from "@foxglove/omgidl-serialization";

const { FoxgloveClient } = wsProtocol;

const args = { url: "", subprotocol: FoxgloveClient.SUPPORTED_SUBPROTOCOL, seconds: 3, out: "", expect: [],
               unsubscribeAfter: 0 };
for (let i = 2; i < process.argv.length; ++i) {
  const a = process.argv[i], v = process.argv[i + 1];
  if (a === "--url") { args.url = v; ++i; }
  else if (a === "--subprotocol") { args.subprotocol = v; ++i; }
  else if (a === "--seconds") { args.seconds = Number(v); ++i; }
  else if (a === "--out") { args.out = v; ++i; }
  else if (a === "--expect-topic") { args.expect.push(v); ++i; }
  else if (a === "--unsubscribe-after") { args.unsubscribeAfter = Number(v); ++i; }
  else { console.error(`foxglove_client: unknown argument ${a}`); process.exit(2); }
}
if (!args.url) { console.error("foxglove_client: --url is required"); process.exit(2); }

const failures = [];
const check = (ok, what) => { if (!ok) failures.push(what); };
const big = (k, v) => (typeof v === "bigint" ? v.toString() : v);

const ws = new WebSocket(args.url, [args.subprotocol]);
const client = new FoxgloveClient({ ws });
let serverInfo = null;
const channels = new Map();  // channel id -> {topic, schemaName, reader, count}
const subscriptions = new Map();  // subscription id -> channel id
const decoded = { state: [], command: [], safety: [] };
let timeFrames = 0, lastTime = 0n, timeWentBack = false, opened = false;
// Unsubscribed: subscription id -> {topic, at (ms), late (messages from 0.5 s after)}.
const unsubscribed = new Map();
let statesAfterUnsubscribe = 0;

client.on("open", () => { opened = true; });
client.on("error", (e) => failures.push(`client error: ${e?.message ?? e}`));
client.on("serverInfo", (info) => { serverInfo = info; });
client.on("status", (s) => failures.push(`server status: ${s.message}`));
client.on("time", ({ timestamp }) => {
  ++timeFrames;
  if (timestamp < lastTime) timeWentBack = true;
  lastTime = timestamp;
});
client.on("advertise", (list) => {
  for (const c of list) {
    check(c.encoding === "cdr", `${c.topic}: encoding ${c.encoding}, not cdr`);
    check(c.schemaEncoding === "omgidl", `${c.topic}: schemaEncoding ${c.schemaEncoding}, not omgidl`);
    let reader = null;
    try {
      reader = new MessageReader(c.schemaName, parseIDL(c.schema));
    } catch (e) {
      failures.push(`${c.topic}: the schema ${c.schemaName} does not parse: ${e.message}`);
      continue;
    }
    channels.set(c.id, { topic: c.topic, schemaName: c.schemaName, reader, count: 0 });
    subscriptions.set(client.subscribe(c.id), c.id);
  }
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const gone = unsubscribed.get(subscriptionId);
  if (gone) {
    if (Date.now() - gone.at > 500) ++gone.late;
    return;
  }
  const id = subscriptions.get(subscriptionId);
  const ch = channels.get(id);
  if (!ch) { failures.push(`a message for subscription ${subscriptionId}, which this client never made`); return; }
  ++ch.count;
  let m;
  try {
    m = ch.reader.readMessage(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
  } catch (e) {
    failures.push(`${ch.topic}: a message does not decode: ${e.message}`);
    return;
  }
  const t = Number(timestamp);
  if (unsubscribed.size && /segway\/state$/.test(ch.topic)) ++statesAfterUnsubscribe;
  if (/segway\/state$/.test(ch.topic))
    decoded.state.push({ receive_ns: t, seq: Number(m.seq), sim_time: m.sim_time, phi: Array.from(m.phi),
                         omega: Array.from(m.omega), applied_voltage: m.applied_voltage, status_flags: m.status_flags,
                         round_trip_ns: Number(m.round_trip_ns), plant_epoch: m.plant_epoch.toString() });
  else if (/segway\/command$/.test(ch.topic))
    decoded.command.push({ state_seq: Number(m.state_seq), voltage: m.voltage, controller_id: m.controller_id });
  else if (/segway\/safety$/.test(ch.topic))
    decoded.safety.push({ mode: m.mode, margin: m.controllability_margin,
                          reason: Buffer.from(Array.from(m.reason)).toString("latin1").replace(/\0.*$/s, "") });
});

if (args.unsubscribeAfter > 0)
  setTimeout(() => {
    for (const [sub, id] of subscriptions) {
      const topic = channels.get(id).topic;
      if (/segway\/state$/.test(topic)) continue;
      client.unsubscribe(sub);
      unsubscribed.set(sub, { topic, at: Date.now(), late: 0 });
    }
    check(unsubscribed.size > 0, "nothing to unsubscribe from");
  }, args.unsubscribeAfter * 1000);

setTimeout(() => {
  check(opened, "the connection never opened");
  for (const u of unsubscribed.values())
    check(u.late === 0, `${u.late} messages on ${u.topic} more than 0.5 s after unsubscribing from it`);
  if (args.unsubscribeAfter > 0) check(statesAfterUnsubscribe > 0, "no state after the other channels' unsubscribe");
  check(ws.protocol === args.subprotocol, `the server answered subprotocol "${ws.protocol}", not "${args.subprotocol}"`);
  check(serverInfo !== null, "no serverInfo");
  if (serverInfo) check(serverInfo.capabilities.includes("time"), "serverInfo has no time capability");
  check(timeFrames > 0, "no time frame");
  check(!timeWentBack, "the server's time went backwards");
  for (const want of args.expect) {
    const ch = [...channels.values()].find((c) => c.topic === want);
    check(ch !== undefined, `no channel ${want}`);
    if (ch) check(ch.count > 0, `no message on ${want}`);
  }
  const summary = {
    subprotocol: ws.protocol, server: serverInfo?.name, metadata: serverInfo?.metadata,
    capabilities: serverInfo?.capabilities, time_frames: timeFrames,
    unsubscribed: [...unsubscribed.values()].map((u) => ({ topic: u.topic, late: u.late })),
    states_after_unsubscribe: statesAfterUnsubscribe,
    channels: [...channels.entries()].map(([id, c]) => ({ id, topic: c.topic, schemaName: c.schemaName, messages: c.count })),
    failures,
  };
  if (args.out) fs.writeFileSync(args.out, JSON.stringify({ ...summary, ...decoded }, big));
  console.log(JSON.stringify(summary, big, 1));
  client.close();
  process.exit(failures.length ? 1 : 0);
}, args.seconds * 1000);

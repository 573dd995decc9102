// Opens an MCAP file with the field's own reader, @mcap/core (Foxglove's), twice: indexed
// (McapIndexedReader: footer, summary and its CRC, chunk indexes, message indexes, each chunk's
// CRC) and streaming (McapStreamReader: every record from the start, chunk CRCs). Prints what
// it found as JSON and fails (exit 1, a line saying why) when either reader refuses the file,
// when the two disagree, when the summary disagrees with the messages, or when an expectation
// is not met. Used by ctest (McapFileOpensInTheFieldsReader, McapFieldsReaderRefusesABrokenFile).
//
//   node mcap_check.mjs FILE [--expect-topic TOPIC:COUNT ...] [--expect-compression zstd|none]
//                            [--expect-min-chunks N]
import { open, readFile } from "node:fs/promises";
import { crc32 } from "node:zlib";

const here = new URL(".", import.meta.url).pathname;
let McapIndexedReader, McapStreamReader, fzstd;
try {
  ({ McapIndexedReader, McapStreamReader } = await import("@mcap/core"));
  fzstd = await import("fzstd");
} catch (e) {
  console.error(`mcap_check: @mcap/core or fzstd is not installed in ${here}node_modules (${e.code ?? e.message});` +
                ` run: npm ci --prefix tests/clients`);
  process.exit(1);
}

function usage(why) {
  console.error(`mcap_check: ${why}\nusage: node mcap_check.mjs FILE [--expect-topic TOPIC:COUNT ...]` +
                ` [--expect-compression zstd|none] [--expect-min-chunks N]`);
  process.exit(2);
}

const args = process.argv.slice(2);
const expectTopics = new Map();
let file, expectCompression, expectMinChunks;
for (let i = 0; i < args.length; ++i) {
  const a = args[i];
  const value = () => (i + 1 < args.length ? args[++i] : usage(`${a} needs a value`));
  if (a === "--expect-topic") {
    const v = value();
    const colon = v.lastIndexOf(":");
    const n = Number(v.slice(colon + 1));
    if (colon <= 0 || !Number.isInteger(n) || n < 0) usage(`--expect-topic ${v}: not TOPIC:COUNT`);
    expectTopics.set(v.slice(0, colon), n);
  } else if (a === "--expect-compression") {
    const v = value();
    expectCompression = v === "none" ? "" : v;
  } else if (a === "--expect-min-chunks") {
    expectMinChunks = Number(value());
  } else if (a.startsWith("--") || file !== undefined) {
    usage(`unknown argument ${a}`);
  } else {
    file = a;
  }
}
if (file === undefined) usage("no FILE");

const problems = [];
const fail = (what) => problems.push(what);
const decompressHandlers = { zstd: (buf, _size) => fzstd.decompress(buf) };
const key = (m) => `${m.channelId}/${m.sequence}/${m.logTime}`;

function refused(reader, e) {
  console.error(`mcap_check: ${file}: @mcap/core's ${reader} refused it: ${e.message}`);
  process.exit(1);
}

// Indexed: what a viewer does when it opens the file.
const handle = await open(file, "r").catch((e) => {
  console.error(`mcap_check: ${file}: ${e.message}`);
  process.exit(1);
});
const readable = {
  size: async () => BigInt((await handle.stat()).size),
  read: async (offset, size) => {
    const buffer = new Uint8Array(Number(size));
    const { bytesRead } = await handle.read(buffer, 0, buffer.length, Number(offset));
    if (bytesRead !== buffer.length) throw new Error(`short read at ${offset}: ${bytesRead} of ${size} bytes`);
    return buffer;
  },
};
const indexed = new Map();  // key -> CRC32 of the data
const indexedCounts = new Map();
let first, last, previous;
let reader;
try {
  reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
  for await (const m of reader.readMessages({ validateCrcs: true })) {
    if (!reader.channelsById.has(m.channelId)) fail(`message ${key(m)} on channel ${m.channelId}, which the summary lacks`);
    if (previous !== undefined && m.logTime < previous) fail(`readMessages: log time ${m.logTime} after ${previous}`);
    previous = m.logTime;
    first ??= m.logTime;
    last = m.logTime;
    if (indexed.has(key(m))) fail(`message ${key(m)} read twice`);
    indexed.set(key(m), crc32(m.data));
    indexedCounts.set(m.channelId, (indexedCounts.get(m.channelId) ?? 0) + 1);
  }
} catch (e) {
  refused("McapIndexedReader", e);
}
await handle.close();

// Streaming: every record from the start, in pieces as if it came over a pipe.
const bytes = await readFile(file);
const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
const streamedCounts = new Map();
const records = new Map();
let dataEnd;
try {
  for (let at = 0; at < bytes.length; at += 65536) {
    stream.append(bytes.subarray(at, Math.min(at + 65536, bytes.length)));
    for (let r; (r = stream.nextRecord()); ) {
      records.set(r.type, (records.get(r.type) ?? 0) + 1);
      if (r.type === "DataEnd") dataEnd = r;
      if (r.type !== "Message") continue;
      const crc = indexed.get(key(r));
      if (crc === undefined) fail(`McapStreamReader found message ${key(r)}, which readMessages did not`);
      else if (crc !== crc32(r.data)) fail(`message ${key(r)}: the two readers read different data`);
      streamedCounts.set(r.channelId, (streamedCounts.get(r.channelId) ?? 0) + 1);
    }
  }
} catch (e) {
  refused("McapStreamReader", e);
}
if (!stream.done())
  fail(`McapStreamReader did not reach the footer and the trailing magic (${stream.bytesRemaining()} bytes left)`);

// The data section's CRC (no @mcap/core reader checks it): all bytes before Data End.
const dataCrc = crc32(bytes.subarray(0, Number(reader.dataEndOffset)));
if (reader.dataSectionCrc === undefined) fail("Data End has no data section CRC");
else if (reader.dataSectionCrc !== dataCrc) fail(`data section CRC ${dataCrc}, Data End says ${reader.dataSectionCrc}`);
if (dataEnd?.dataSectionCrc !== reader.dataSectionCrc) fail("the streamed Data End differs from the indexed one");

// The summary against the messages.
const stats = reader.statistics;
const total = [...indexedCounts.values()].reduce((a, b) => a + b, 0);
if (!stats) fail("no Statistics record");
else {
  if (stats.messageCount !== BigInt(total)) fail(`Statistics: ${stats.messageCount} messages, readMessages read ${total}`);
  if (stats.chunkCount !== reader.chunkIndexes.length)
    fail(`Statistics: ${stats.chunkCount} chunks, ${reader.chunkIndexes.length} chunk indexes`);
  if (total > 0 && (stats.messageStartTime !== first || stats.messageEndTime !== last))
    fail(`Statistics: times ${stats.messageStartTime}..${stats.messageEndTime}, the messages ${first}..${last}`);
  if (stats.channelCount !== reader.channelsById.size)
    fail(`Statistics: ${stats.channelCount} channels, the summary has ${reader.channelsById.size}`);
}
if ((records.get("ChunkIndex") ?? 0) !== reader.chunkIndexes.length)
  fail("the streamed summary's chunk indexes differ from the indexed");
if (reader.summaryOffsetsByOpcode.size === 0) fail("no Summary Offset records");

const channels = [...reader.channelsById.values()].map((c) => {
  const schema = reader.schemasById.get(c.schemaId);
  if (c.schemaId !== 0 && !schema) fail(`channel ${c.topic}: schema ${c.schemaId} is not in the summary`);
  const messages = indexedCounts.get(c.id) ?? 0;
  const streamed = streamedCounts.get(c.id) ?? 0;
  if (streamed !== messages) fail(`${c.topic}: ${messages} messages indexed, ${streamed} streamed`);
  const counted = stats?.channelMessageCounts.get(c.id) ?? 0n;
  if (counted !== BigInt(messages)) fail(`${c.topic}: Statistics count ${counted} messages, readMessages read ${messages}`);
  return {
    id: c.id, topic: c.topic, messageEncoding: c.messageEncoding, schemaName: schema?.name ?? null,
    schemaEncoding: schema?.encoding ?? null, metadata: Object.fromEntries(c.metadata), messages,
  };
});
const compression = [...new Set(reader.chunkIndexes.map((c) => c.compression))];
const sum = (f) => reader.chunkIndexes.reduce((a, c) => a + f(c), 0n).toString();
const summary = {
  file, library: reader.header.library, profile: reader.header.profile, channels,
  messages: total, startTime: first?.toString() ?? null, endTime: last?.toString() ?? null,
  chunks: reader.chunkIndexes.length, compression, compressedBytes: sum((c) => c.compressedSize),
  uncompressedBytes: sum((c) => c.uncompressedSize), records: Object.fromEntries(records),
  dataSectionCrc: reader.dataSectionCrc, summaryCrc: reader.footer.summaryCrc,
};
console.log(JSON.stringify(summary, null, 2));

for (const [topic, n] of expectTopics) {
  const c = channels.find((x) => x.topic === topic);
  if (!c) fail(`expected topic ${topic}: not in the file`);
  else if (c.messages !== n) fail(`expected ${n} messages on ${topic}, read ${c.messages}`);
}
if (expectCompression !== undefined && (compression.length !== 1 || compression[0] !== expectCompression))
  fail(`expected every chunk compressed '${expectCompression}', found ${JSON.stringify(compression)}`);
if (expectMinChunks !== undefined && reader.chunkIndexes.length < expectMinChunks)
  fail(`expected at least ${expectMinChunks} chunks, found ${reader.chunkIndexes.length}`);

if (problems.length > 0) {
  for (const p of problems) console.error(`mcap_check: ${file}: ${p}`);
  process.exit(1);
}
console.error(`mcap_check: ${file}: OK (${total} messages on ${channels.length} channels in ${summary.chunks} chunks,` +
              ` both @mcap/core readers, CRCs checked)`);

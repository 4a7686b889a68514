// Reads a swarmsim recording.mcap with the MCAP reference reader (@mcap/core) and prints what it
// found as one JSON object, for tests/world_server/test_recording.cpp to compare with our own
// reader. Usage: node read_recording.mjs FILE.mcap
//
// Both of @mcap/core's readers are used: the indexed reader (footer, summary, chunk and message
// indexes, random access) and the stream reader (every record from the start, chunk CRCs
// checked). The data section's CRC is checked here with @foxglove/crc, @mcap/core's own CRC.
import { open } from "node:fs/promises";
import { readFileSync } from "node:fs";
import { McapIndexedReader, McapStreamReader } from "@mcap/core";
import { crc32 } from "@foxglove/crc";
import { decompress } from "fzstd";

const path = process.argv[2];
if (!path) {
  console.error("usage: node read_recording.mjs FILE.mcap");
  process.exit(2);
}
const decompressHandlers = {
  zstd: (buffer, decompressedSize) => {
    const out = decompress(buffer, new Uint8Array(Number(decompressedSize)));
    if (out.length !== Number(decompressedSize)) throw new Error("zstd chunk of the wrong size");
    return out;
  },
};

const handle = await open(path, "r");
const readable = {
  size: async () => BigInt((await handle.stat()).size),
  read: async (offset, size) => {
    const buffer = new Uint8Array(Number(size));
    const { bytesRead } = await handle.read(buffer, 0, Number(size), Number(offset));
    if (bytesRead !== Number(size)) throw new Error("short read");
    return buffer;
  },
};
const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
const topicOf = (id) => reader.channelsById.get(id).topic;

const out = {
  library: reader.header.library,
  profile: reader.header.profile,
  channels: {},
  statistics: {
    message_count: Number(reader.statistics?.messageCount ?? -1),
    chunk_count: reader.statistics?.chunkCount ?? -1,
    channel_message_counts: {},
  },
  chunk_compressions: [...new Set(reader.chunkIndexes.map((c) => c.compression))],
  metadata: {},
  indexed_counts: {},
  stream_counts: {},
  first: {},
  last: {},
};
for (const ch of reader.channelsById.values()) {
  const schema = reader.schemasById.get(ch.schemaId);
  out.channels[ch.topic] = {
    message_encoding: ch.messageEncoding,
    schema_name: schema.name,
    schema_encoding: schema.encoding,
    schema_parses: (() => {
      try {
        return typeof JSON.parse(new TextDecoder().decode(schema.data)) === "object";
      } catch {
        return false;
      }
    })(),
  };
}
for (const [id, n] of reader.statistics?.channelMessageCounts ?? []) {
  out.statistics.channel_message_counts[topicOf(id)] = Number(n);
}
for await (const m of reader.readMetadata()) {
  out.metadata[m.name] = Object.fromEntries(m.metadata);
}

// Indexed: every message in log-time order, CRCs checked; the first and last message of each
// topic decoded.
const decoder = new TextDecoder();
for await (const m of reader.readMessages({ validateCrcs: true })) {
  const topic = topicOf(m.channelId);
  out.indexed_counts[topic] = (out.indexed_counts[topic] ?? 0) + 1;
  if (!(topic in out.first)) out.first[topic] = JSON.parse(decoder.decode(m.data));
  out.last[topic] = m.data;
}
for (const topic of Object.keys(out.last)) out.last[topic] = JSON.parse(decoder.decode(out.last[topic]));
await handle.close();

// Stream: the whole file from its first byte.
const bytes = readFileSync(path);
const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
stream.append(bytes);
const streamChannels = new Map();
let records = 0;
let footer = false;
for (let record; (record = stream.nextRecord()); ) {
  ++records;
  if (record.type === "Channel") streamChannels.set(record.id, record.topic);
  if (record.type === "Message") {
    const topic = streamChannels.get(record.channelId);
    out.stream_counts[topic] = (out.stream_counts[topic] ?? 0) + 1;
  }
  if (record.type === "Footer") footer = true;
}
out.stream_done = stream.done();
out.stream_footer = footer;
out.stream_records = records;
out.data_section_crc_matches =
  reader.dataSectionCrc !== undefined &&
  reader.dataSectionCrc !== 0 &&
  crc32(bytes.subarray(0, Number(reader.dataEndOffset))) === reader.dataSectionCrc;
console.log(JSON.stringify(out));

// The Node test client of hooke's live Foxglove stream: connects with @foxglove/ws-protocol's
// FoxgloveClient over a `ws` WebSocket that asks for the subprotocol `foxglove.sdk.v1` (the
// Rust server refuses the client's default, `foxglove.websocket.v1`), subscribes to
// `/hooke/scene` and `/hooke/energy`, decodes one message of each, waits for a time broadcast
// and prints what it found as one JSON line. Usage: node live_client.js URL [TIMEOUT_S]. Exit 0: found; 1: error; 2: timed out.
"use strict";
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const WebSocket = require("ws");

const url = process.argv[2];
const timeout = Number(process.argv[3] ?? 30) * 1000;

/** Protobuf fields of `bytes` as [field number, wire type, value] (value: Uint8Array for
 * length-delimited fields, the offset of the 8 bytes for fixed64, a Number for varints). */
function fields(bytes) {
  const out = [];
  let i = 0;
  const varint = () => {
    let v = 0;
    let scale = 1;
    for (;;) {
      const b = bytes[i++];
      if (b === undefined) throw new Error("truncated varint");
      v += (b & 0x7f) * scale;
      scale *= 128;
      if (b < 0x80) return v;
    }
  };
  while (i < bytes.length) {
    const key = varint();
    const [field, wire] = [Math.floor(key / 8), key % 8];
    if (wire === 0) out.push([field, wire, varint()]);
    else if (wire === 1) { out.push([field, wire, i]); i += 8; }
    else if (wire === 2) { const n = varint(); out.push([field, wire, bytes.subarray(i, i + n)]); i += n; }
    else if (wire === 5) { out.push([field, wire, i]); i += 4; }
    else throw new Error(`wire type ${wire}`);
  }
  return out;
}

/** foxglove.SceneUpdate: its entities (field 2), each entity's triangle lists (field 12) and
 * their points (field 2: foxglove.Point3, doubles x = 1, y = 2, z = 3). */
function decodeScene(bytes) {
  const entities = fields(bytes).filter(([f]) => f === 2).map(([, , e]) => e);
  const triangles = entities.flatMap((e) => fields(e).filter(([f]) => f === 12).map(([, , t]) => t));
  const points = triangles.map((t) =>
    fields(t).filter(([f]) => f === 2).map(([, , p]) => {
      const xyz = [0, 0, 0];
      const view = new DataView(p.buffer, p.byteOffset, p.byteLength);
      for (const [f, w, at] of fields(p)) if (w === 1 && f >= 1 && f <= 3) xyz[f - 1] = view.getFloat64(at, true);
      return xyz;
    }),
  );
  return { entities: entities.length, triangle_lists: triangles.length, points };
}

const ws = new WebSocket(url, ["foxglove.sdk.v1"]);
const client = new FoxgloveClient({ ws });
const found = { protocol: null, server: null, capabilities: [], channels: [], times: 0 };
const subs = new Map();
const timer = setTimeout(() => { console.error("timed out", JSON.stringify(found)); process.exit(2); }, timeout);

client.on("open", () => { found.protocol = ws.protocol; });
client.on("error", (e) => { console.error(String(e && e.message ? e.message : e)); clearTimeout(timer); process.exit(1); });
client.on("serverInfo", (info) => { found.server = info.name; found.capabilities = info.capabilities; });
/** Prints what was found and exits, once a scene, an energy message and a time broadcast came
 * (a client that joins between a frame's time broadcast and its messages sees those first). */
function finishIfDone() {
  if (found.scene && found.energy && found.times >= 1) {
    clearTimeout(timer);
    console.log(JSON.stringify(found));
    client.close();
    process.exit(0);
  }
}
client.on("time", () => { found.times += 1; finishIfDone(); });
client.on("advertise", (channels) => {
  for (const c of channels) {
    found.channels.push({ topic: c.topic, encoding: c.encoding, schemaName: c.schemaName });
    if (c.topic === "/hooke/scene" || c.topic === "/hooke/energy") subs.set(client.subscribe(c.id), c.topic);
  }
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const topic = subs.get(subscriptionId);
  const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
  if (topic === "/hooke/scene" && !found.scene) found.scene = { log_time: String(timestamp), ...decodeScene(bytes) };
  if (topic === "/hooke/energy" && !found.energy) found.energy = JSON.parse(new TextDecoder().decode(bytes));
  finishIfDone();
});

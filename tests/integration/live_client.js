// SPDX-License-Identifier: MIT
// A Foxglove viewer for the live-view tests: Foxglove's own client library
// (@foxglove/ws-protocol, with the `ws` WebSocket) connects to `hil run --live`, subscribes to
// every channel it advertises (or those named), and prints what it received as one JSON object
// when the server closes the connection (or after --timeout-s).
// Usage: node live_client.js ws://HOST:PORT [--topics /a,/b] [--timeout-s 60] [--unsubscribe-after N]
"use strict";
const path = require("path");
const nodeModules = process.env.HIL_NODE_MODULES;
const { FoxgloveClient } = require(path.join(nodeModules, "@foxglove/ws-protocol"));
const WebSocket = require(path.join(nodeModules, "ws"));

const args = process.argv.slice(2);
const url = args[0];
let topics = null;
let timeoutS = 60;
for (let i = 1; i < args.length; i += 2) {
  if (args[i] === "--topics") topics = args[i + 1].split(",");
  else if (args[i] === "--timeout-s") timeoutS = Number(args[i + 1]);
  else throw new Error(`unknown argument ${args[i]}`);
}

const out = {
  serverInfo: null,
  channels: [],
  subscribed: {},   // subscription id -> topic
  messages: {},     // topic -> [{t: timestamp ns as text, data: payload text}]
  times: [],        // Time messages, ns as text
  statuses: [],
  close: null,
  errors: [],
  timedOut: false,
};
const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
const decoder = new TextDecoder();
client.on("serverInfo", (info) => { out.serverInfo = info; });
client.on("status", (s) => { out.statuses.push({ level: s.level, message: s.message }); });
client.on("advertise", (channels) => {
  for (const c of channels) {
    out.channels.push({ id: c.id, topic: c.topic, encoding: c.encoding, schemaName: c.schemaName,
                        schemaEncoding: c.schemaEncoding, schema: c.schema });
    if (topics === null || topics.includes(c.topic)) {
      const id = client.subscribe(c.id);
      out.subscribed[id] = c.topic;
      out.messages[c.topic] = [];
    }
  }
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const topic = out.subscribed[subscriptionId];
  if (topic === undefined) { out.errors.push(`message for unknown subscription ${subscriptionId}`); return; }
  out.messages[topic].push({ t: timestamp.toString(),
                             data: decoder.decode(new Uint8Array(data.buffer, data.byteOffset, data.byteLength)) });
});
client.on("time", ({ timestamp }) => { out.times.push(timestamp.toString()); });
client.on("error", (e) => { out.errors.push(String(e && e.message ? e.message : e)); });
let done = false;
function finish() {
  if (done) return;
  done = true;
  // Exits once all of it is written (a pipe takes 64 KiB at a time).
  process.stdout.write(JSON.stringify(out) + "\n", () => process.exit(0));
}
ws.on("close", (code, reason) => { out.close = { code, reason: reason.toString() }; finish(); });
setTimeout(() => { out.timedOut = true; finish(); }, timeoutS * 1000);

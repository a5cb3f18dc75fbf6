// The one WebSocket to the console: messages in (JSON, and JPEG frames as blobs), commands
// out, each with an id its reply repeats; it reconnects a second after it closes.

import { $, say, token } from "./dom.js";
import { stats } from "./store.js";

let socket = null;
let nextId = 1;
const pending = new Map();

// onMessage(message) for each JSON message, onFrame(blob) for each camera frame
export function connect(onMessage, onFrame) {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  socket = new WebSocket(`${scheme}://${location.host}/ws${token ? `?token=${encodeURIComponent(token)}` : ""}`);
  socket.binaryType = "blob";
  socket.onopen = () => { $("connection").textContent = "connected"; $("connection").className = "badge up"; };
  socket.onclose = () => {
    $("connection").textContent = "disconnected"; $("connection").className = "badge down";
    for (const resolve of pending.values()) resolve({ ok: false, reason: "disconnected" });
    pending.clear();
    setTimeout(() => connect(onMessage, onFrame), 1000);
  };
  socket.onmessage = (event) => {
    if (typeof event.data === "string") onMessage(JSON.parse(event.data));
    else onFrame(event.data);
  };
}

// a reply: to the command that waits for it, or said on the page if refused
export function answered(reply) {
  const resolve = pending.get(reply.id);
  if (resolve) { pending.delete(reply.id); resolve(reply); }
  else if (!reply.ok) say(reply.reason, true);
}

function send(message) {
  return new Promise((resolve) => {
    if (!socket || socket.readyState !== WebSocket.OPEN) { resolve({ ok: false, reason: "not connected" }); return; }
    const id = nextId++;
    pending.set(id, resolve);
    socket.send(JSON.stringify({ ...message, id }));
  });
}

// send a command; a refusal is said on the page, a result goes to done(result)
export async function command(message, done) {
  const reply = await send(message);
  stats.replies.push(reply);
  if (!reply.ok) say(`${message.type} refused: ${reply.reason}`, true);
  else if (done) done(reply.result ?? {});
  return reply;
}

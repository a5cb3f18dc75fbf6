// Manual drive: W/A/S/D held on the table view drive the chosen robot, ten commands a
// second; releasing the keys, Shift, the page losing focus or going hidden stop it. Space
// is STOP ALL.

import { $, fmt, say } from "./dom.js";
import { command } from "./socket.js";

const DRIVE_PERIOD_MS = 100;
const held = new Set();
let driving = false;

function wish() {
  const v = Number($("drive-speed").value) || 0.04;
  const forward = (held.has("w") ? 1 : 0) - (held.has("s") ? 1 : 0);
  const turn = (held.has("a") ? 1 : 0) - (held.has("d") ? 1 : 0);
  return { v_m_s: forward * v, w_rad_s: turn * 1.5 };
}

function stopDriving() {
  held.clear();
  if (!driving) return;
  driving = false;
  $("drive-state").textContent = "stopped";
  const robot = Number($("drive-robot").value);
  command({ type: "drive", robot, v_m_s: 0, w_rad_s: 0 }).then(() => command({ type: "stop", robot }));
}

function typing(event) { return ["INPUT", "SELECT", "TEXTAREA"].includes(event.target.tagName); }

export function wireDrive() {
  setInterval(() => {
    if (held.size === 0) return;
    driving = true;
    const { v_m_s, w_rad_s } = wish();
    $("drive-state").textContent = `driving robot ${$("drive-robot").value}: ${fmt(v_m_s, 3)} m/s, ${fmt(w_rad_s, 1)} rad/s`;
    command({ type: "drive", robot: Number($("drive-robot").value), v_m_s, w_rad_s });
  }, DRIVE_PERIOD_MS);

  document.addEventListener("keydown", (event) => {
    if (event.code === "Space" && !typing(event)) {
      event.preventDefault();
      stopDriving();
      command({ type: "stop_all" }, () => say("every robot stopped"));
      return;
    }
    if (event.key === "Shift") { stopDriving(); return; }
    const key = event.key.toLowerCase();
    if ("wasd".includes(key) && key.length === 1 && !typing(event)) { event.preventDefault(); held.add(key); }
  });
  document.addEventListener("keyup", (event) => {
    const key = event.key.toLowerCase();
    if (!held.has(key)) return;
    held.delete(key);
    if (held.size === 0) stopDriving();
  });
  window.addEventListener("blur", stopDriving);
  document.addEventListener("visibilitychange", () => { if (document.hidden) stopDriving(); });
}

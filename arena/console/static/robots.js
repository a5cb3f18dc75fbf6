// The robot list: per robot its state and hold, pose, speed, battery and radio, with its
// buttons; past COMPACT robots a tile per robot and the list of the pinned and the failed.
// Also what the state says of the whole table: the clock, a lost device, a stale view.

import { $, fmt } from "./dom.js";
import { command } from "./socket.js";
import { color, ui } from "./store.js";

export const COMPACT = 16;
/* Past this many robots the motion section is compact: a tile per robot (its state in
   colour, its pose and hold in the tooltip) and the table lists only the robots pinned by a
   click and those that failed, so a swarm of a hundred stays readable and cheap to draw. */

export function showLost(lost) {
  // A lost camera or coordinator: every robot was sent a stop; the operator reconnects here.
  const banner = $("lost");
  if (!lost) { banner.hidden = true; document.body.classList.remove("device-lost"); return; }
  $("lost-text").textContent = `${lost.what} lost at ${fmt(lost.t_s, 2)} s: ${lost.why}. ` +
    "Every robot was sent a stop.";
  banner.hidden = false;
  document.body.classList.add("device-lost");
}

export function showStale(age) {
  // The view is marked stale when no camera frame came for a second: the server's frames are
  // that old, or none reached this page (unless the twin is paused).
  const stale = $("stale");
  const unseen = ui.lastFrameWall === null || ui.state?.paused ? null : (Date.now() - ui.lastFrameWall) / 1000;
  const staleFor = Math.max(age ?? 0, unseen ?? 0) || null;
  if (staleFor !== null && staleFor > 1.0) {
    stale.textContent = `no camera frame for ${fmt(staleFor, 1)} s`;
    stale.hidden = false;
  } else {
    stale.hidden = true;
  }
}

function updateFleet(robots) {
  const compact = robots.length > COMPACT;
  $("fleet").hidden = !compact;
  if (!compact) return;
  const tiles = $("fleet-tiles");
  const counts = {};
  for (const robot of robots) {
    counts[robot.state] = (counts[robot.state] ?? 0) + 1;
    let tile = tiles.querySelector(`span[data-robot="${robot.id}"]`);
    if (!tile) {
      tile = document.createElement("span");
      tile.dataset.robot = robot.id;
      tile.textContent = robot.id;
      tile.addEventListener("click", () => {
        if (ui.pinned.has(robot.id)) ui.pinned.delete(robot.id); else ui.pinned.add(robot.id);
        tile.classList.toggle("pinned", ui.pinned.has(robot.id));
        listed(robot.id, robot.state, true);
      });
      tiles.appendChild(tile);
    }
    tile.className = `state-${robot.state}` + (ui.pinned.has(robot.id) ? " pinned" : "");
    const [x, y, phi] = robot.pose;
    tile.title = `robot ${robot.id}: ${robot.state}${robot.hold ? ` (${robot.hold_text})` : ""}, ` +
      `${fmt(x, 3)}, ${fmt(y, 3)} m, ${fmt(phi * 180 / Math.PI, 0)} deg`;
  }
  $("fleet-summary").textContent = `${robots.length} robots: ` +
    Object.entries(counts).sort().map(([name, count]) => `${count} ${name}`).join(", ");
}

function listed(rid, robotState, compact) {
  /* whether robot rid's row is shown: always for a small fleet, else when pinned or failed
     (held robots are red tiles: in a jam most of a swarm is held) */
  const row = $("robots").querySelector(`tr[data-robot="${rid}"]`);
  const show = !compact || ui.pinned.has(rid) || robotState === "failed";
  if (row) row.classList.toggle("hidden", !show);
  return show;
}

function newRow(robot) {
  const row = document.createElement("tr");
  row.dataset.robot = robot.id;
  row.innerHTML = `<td style="color:${color(robot.id)};font-weight:700">${robot.id}</td><td class="state"></td>` +
    `<td class="pose"></td><td class="speed"></td><td class="battery"></td><td class="radio"></td>` +
    `<td class="actions"><div><button data-do="start">start</button><button data-do="stop">stop</button>` +
    `<button data-do="override">override</button><button data-do="battery">battery</button></div></td>`;
  row.querySelectorAll("button").forEach((button) =>
    button.addEventListener("click", () => command({ type: button.dataset.do, robot: robot.id })));
  return row;
}

function fillRow(row, robot, lost) {
  const stateCell = row.querySelector(".state");
  const by = robot.hold_by.length ? ` by ${robot.hold_by.join(", ")}` : "";
  stateCell.textContent = robot.state + (robot.hold ? ` (${robot.hold.replace("_", " ")}${by})` : "");
  stateCell.title = robot.hold ? robot.hold_text : robot.reason;
  if (robot.reason) stateCell.textContent += `: ${robot.reason}`;
  stateCell.className = `state state-${robot.state}`;
  if (lost) {
    stateCell.textContent += ` (${lost.what} lost: stopped)`;
    stateCell.classList.add("lost");
  }
  const [x, y, phi] = robot.pose;
  row.querySelector(".pose").textContent = `${fmt(x, 3)}, ${fmt(y, 3)}, ${fmt(phi * 180 / Math.PI, 0)}`;
  // a number and its unit never part (NBSP) where the narrow table wraps a cell
  row.querySelector(".speed").textContent = `${fmt(robot.v_m_s * 1000, 0)}\u00a0mm/s, ${fmt(robot.w_rad_s, 2)}`;
  row.querySelector(".battery").textContent = robot.battery_v === null ? "-" : `${robot.battery_pct}\u00a0% (${fmt(robot.battery_v, 2)}\u00a0V)`;
  row.querySelector(".radio").textContent = robot.delivery === null || robot.delivery === undefined ? "-" : `${fmt(robot.delivery * 100, 0)}\u00a0%`;
}

export function updateState(state) {
  $("clock").textContent = `t = ${fmt(state.t_s ?? 0, 1)} s${state.paused ? " (paused)" : ""}`;
  showLost(state.lost);
  showStale(state.frame_age_s);
  if (!state.robots) return;
  updateFleet(state.robots);
  const body = $("robots").querySelector("tbody");
  for (const robot of state.robots) {
    const track = (ui.tracks[robot.id] ??= []);
    const last = track[track.length - 1];
    if (!last || Math.hypot(last[0] - robot.pose[0], last[1] - robot.pose[1]) > 0.003) {
      track.push([robot.pose[0], robot.pose[1]]);
    }
    if (!listed(robot.id, robot.state, state.robots.length > COMPACT)) continue;  // a swarm's row is filled only when shown
    let row = body.querySelector(`tr[data-robot="${robot.id}"]`);
    if (!row) {
      row = newRow(robot);
      body.appendChild(row);
    }
    fillRow(row, robot, state.lost);
  }
}

// a new mission: no rows, no tiles, nothing pinned
export function clearRobots() {
  $("robots").querySelector("tbody").innerHTML = "";
  $("fleet-tiles").innerHTML = "";
  ui.pinned.clear();
}

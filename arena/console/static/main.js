// The operator console's page: one WebSocket to the mission (socket.js), the table view
// (canvas.js), the robot list (robots.js), the planning panel, the controls and the manual
// drive, the Lab panel and the results. This module routes each message the console sends
// to the part of the page it changes, and wires the parts up.

import { $, fillSelect, say } from "./dom.js";
import { draw, restyle, unpackTree } from "./canvas.js";
import { showSpeed, wireControls } from "./controls.js";
import { wireDrive } from "./drive.js";
import { toCanvas, toTable } from "./geometry.js";
import { attachLab, wireLab } from "./lab.js";
import { listCrossings, showPlanner, showProgress, wirePlanning } from "./planning.js";
import { showPlot, showPlots, wireResults } from "./results.js";
import { clearRobots, showLost, showStale, updateState } from "./robots.js";
import { answered, connect } from "./socket.js";
import { learnHolds, stats, ui } from "./store.js";

const view = $("view");
let frameStamp = null;

async function showFrame(blob) {
  const stamp = frameStamp;
  const bitmap = await createImageBitmap(blob);
  if (ui.image) ui.image.close();
  ui.image = bitmap;
  ui.lastFrameWall = Date.now();
  stats.frames += 1;
  if (stamp !== null) {
    stats.latencies.push(Date.now() - stamp);
    if (stats.latencies.length > 2000) stats.latencies.shift();
  }
  draw();
}

function setUp(hello) {
  ui.hello = hello;
  learnHolds(hello.hold_reasons);
  ui.routes = {};
  for (const route of hello.routes ?? []) ui.routes[route.robot] = route;
  ui.tracks = {};
  for (const [rid, points] of Object.entries(hello.tracks ?? {})) ui.tracks[rid] = points;
  ui.crossings = hello.crossings ?? [];
  ui.tree = null;
  fillSelect($("plan-robot"), hello.robots ?? []);
  fillSelect($("drive-robot"), hello.robots ?? []);
  fillSelect($("planner"), hello.planners ?? [], hello.planner?.planner);
  fillSelect($("scenario"), hello.scenarios ?? [], hello.scenario);
  $("driving").textContent = hello.controller ? `controller ${hello.controller}, safety ${hello.safety}` : "";
  showPlanner(hello.planner);
  if (hello.image_px) {
    view.width = hello.frame_width_px;
    view.height = Math.round(hello.image_px[1] * hello.frame_width_px / hello.image_px[0]);
  }
  showSpeed(hello.speed);
  const twin = hello.backend === "twin";
  $("twin").style.display = twin ? "" : "none";
  $("box-mode-label").style.display = twin ? "" : "none";
  showPlots(hello.plots);
  clearRobots();
  listCrossings();
  if (hello.error) say(hello.error, true);
  attachLab(hello.lab === true);
  restyle();
  draw();
}

function handle(message) {
  switch (message.type) {
    case "hello": setUp(message); break;
    case "state":
      ui.state = message;
      stats.states += 1;
      frameStamp = message.frame ? message.wall_ms : null;
      updateState(message);
      if (!message.frame) draw();
      break;
    case "route":
      message.tree = unpackTree(message.tree);
      ui.routes[message.robot] = message;
      if (ui.tree && ui.tree.robot === message.robot) ui.tree = null;
      restyle();
      draw();
      break;
    case "tree":
      ui.tree = { ...message, ...unpackTree(message) };
      restyle();
      showProgress(message);
      draw();
      break;
    case "crossings": ui.crossings = message.crossings; listCrossings(); break;
    case "hold":
      if (message.end_s === null) say(`robot ${message.robot_id} held: ${message.reason.replace("_", " ")}` +
        (message.by.length ? ` by ${message.by.join(", ")}` : ""));
      break;
    case "finished":
      say(message.reached ? `robot ${message.robot} reached its goal` : `robot ${message.robot}: ${message.reason}`);
      break;
    case "plot": showPlot(message.robot, message.url); break;
    case "lost": showLost(message); break;
    case "error": say(message.message, true); break;
    case "reply": answered(message); break;
    default: break;
  }
}

wirePlanning();
wireControls();
wireDrive();
wireLab();
wireResults();

let shown = 0;
setInterval(() => {
  $("fps").textContent = `${stats.frames - shown} frames/s`;
  shown = stats.frames;
}, 1000);
setInterval(() => showStale(ui.state?.frame_age_s), 250);

// what a test reads of the page
window.consoleView = {
  toCanvas,
  toTable,
  get hello() { return ui.hello; },
  get state() { return ui.state; },
  get routes() { return ui.routes; },
  get holdColours() { return Object.fromEntries(ui.holdColours); },
};

connect(handle, showFrame);

// The table view: the camera frame, and over it in table metres the map, the guard band,
// trees and routes (drawn once into a layer of their own until they change), the tracks,
// the crossings, each robot with its monitor circles in its hold's colour, the clicked
// points and the box being dragged. A watched lab job's frame takes the view instead.

import { $ } from "./dom.js";
import { bent, toCanvas } from "./geometry.js";
import { color, holdColour, lab, ui } from "./store.js";

const view = $("view");
const screen = view.getContext("2d");
const layer = document.createElement("canvas");
const layerCtx = layer.getContext("2d");
let layerStale = true;
let ctx = screen;

// the layer is drawn again at the next draw (a route, a tree, a new map)
export function restyle() { layerStale = true; }

function polyline(points, stroke, width = 1, closed = false, fill = null) {
  if (!points || points.length < 2) return;
  ctx.beginPath();
  bent(points, closed).forEach((p, k) => { const [x, y] = toCanvas(p); if (k === 0) ctx.moveTo(x, y); else ctx.lineTo(x, y); });
  if (closed) ctx.closePath();
  if (fill) { ctx.fillStyle = fill; ctx.fill(); }
  ctx.strokeStyle = stroke; ctx.lineWidth = width; ctx.stroke();
}

function dot(point, radiusPx, fill, stroke = null) {
  const [x, y] = toCanvas(point);
  ctx.beginPath(); ctx.arc(x, y, radiusPx, 0, 2 * Math.PI);
  ctx.fillStyle = fill; ctx.fill();
  if (stroke) { ctx.strokeStyle = stroke; ctx.lineWidth = 1.5; ctx.stroke(); }
}

function circleMetres(centre, radiusM, stroke) {
  const [x, y] = toCanvas(centre);
  const [x2] = toCanvas([centre[0] + radiusM, centre[1]]);
  ctx.beginPath(); ctx.arc(x, y, Math.abs(x2 - x), 0, 2 * Math.PI);
  ctx.strokeStyle = stroke; ctx.lineWidth = 2; ctx.stroke();
}

// a tree as the server packs it: base64 of float32 (x, y) pairs and of int32 parents
export function unpackTree(packed) {
  const bytes = (text) => Uint8Array.from(atob(text), (c) => c.charCodeAt(0)).buffer;
  return { nodes: new Float32Array(bytes(packed.nodes)), parents: new Int32Array(bytes(packed.parents)) };
}

function drawTree(tree, stroke) {
  const { nodes, parents } = tree;
  ctx.beginPath();
  for (let k = 1; k < parents.length; k++) {
    const p = parents[k];
    if (p < 0) continue;
    const [x0, y0] = toCanvas([nodes[2 * p], nodes[2 * p + 1]]);
    const [x1, y1] = toCanvas([nodes[2 * k], nodes[2 * k + 1]]);
    ctx.moveTo(x0, y0); ctx.lineTo(x1, y1);
  }
  ctx.strokeStyle = stroke; ctx.lineWidth = 0.7; ctx.stroke();
}

function drawLayer() {
  const h = ui.hello;
  layer.width = view.width; layer.height = view.height;
  ctx = layerCtx;
  for (const edge of h.guard_band ?? []) polyline(edge, "rgba(255,150,0,0.9)", 1, true);
  for (const outline of h.obstacles ?? []) polyline(outline, "#c03030", 1.5, true);
  if (ui.tree) drawTree(ui.tree, "rgba(60,170,60,0.8)");
  for (const [rid, route] of Object.entries(ui.routes)) {
    const chosen = Number(rid) === Number($("plan-robot").value);
    if (chosen && !ui.tree && route.tree) drawTree(route.tree, "rgba(120,200,120,0.25)");
    polyline(route.route, color(Number(rid)), 2.5);
  }
  ctx = screen;
  layerStale = false;
}

function drawRobots(circles) {
  for (const robot of ui.state?.robots ?? []) {
    const [x, y, phi] = robot.pose;
    const c = Math.cos(phi), s = Math.sin(phi);
    const hold = holdColour(robot.hold);
    if (circles) {  // the safety filter's rules are circles: draw them
      circleMetres([x + circles.front_m * c, y + circles.front_m * s], circles.radius_m, hold);
      circleMetres([x - circles.rear_m * c, y - circles.rear_m * s], circles.radius_m, hold);
    }
    dot([x, y], 6, color(robot.id), "#fff");
    polyline([[x, y], [x + 0.05 * c, y + 0.05 * s]], "#fff", 2.5);
    const [lx, ly] = toCanvas([x, y]);
    ctx.fillStyle = "#fff"; ctx.font = "bold 13px system-ui"; ctx.fillText(String(robot.id), lx + 9, ly - 9);
    if (robot.goal) dot(robot.goal, 4, color(robot.id));
  }
}

export function draw() {
  const h = ui.hello;
  ctx.fillStyle = "#333"; ctx.fillRect(0, 0, view.width, view.height);
  if (lab.watching !== null) { drawLabJob(); return; }
  if (ui.image) ctx.drawImage(ui.image, 0, 0, view.width, view.height);
  if (!h) return;
  if (layerStale) drawLayer();
  ctx.drawImage(layer, 0, 0);
  for (const [rid, points] of Object.entries(ui.tracks)) polyline(points, color(Number(rid)), 1.5);
  for (const crossing of ui.crossings) {
    const [x, y] = toCanvas(crossing.point_m);
    ctx.strokeStyle = "#ff0"; ctx.lineWidth = 3;
    ctx.beginPath(); ctx.moveTo(x - 7, y - 7); ctx.lineTo(x + 7, y + 7); ctx.moveTo(x + 7, y - 7); ctx.lineTo(x - 7, y + 7); ctx.stroke();
  }
  drawRobots(h.circles);
  if (ui.start) dot(ui.start, 7, "#1060ff", "#fff");
  if (ui.goal) dot(ui.goal, 7, "#e01010", "#fff");
  if (ui.box?.to) {
    const [a, b] = [ui.box.from, ui.box.to];
    polyline([[a[0], a[1]], [b[0], a[1]], [b[0], b[1]], [a[0], b[1]]], "#000", 2, true, "rgba(30,30,30,0.5)");
  }
}

function drawLabJob() {
  if (lab.image) {
    const fit = Math.min(view.width / lab.image.width, view.height / lab.image.height);
    const w = lab.image.width * fit, h = lab.image.height * fit;
    ctx.drawImage(lab.image, (view.width - w) / 2, (view.height - h) / 2, w, h);
  }
  ctx.fillStyle = "rgba(20,90,70,0.85)"; ctx.fillRect(0, 0, view.width, 26);
  ctx.fillStyle = "#fff"; ctx.font = "bold 14px system-ui";
  ctx.fillText($("lab-watch-text").textContent, 8, 18);
}

// The operator console's page: one WebSocket to the mission, a canvas with the camera
// frame and overlays in table metres, the planning and motion panels.

const $ = (id) => document.getElementById(id);
const token = new URLSearchParams(location.search).get("token");
const COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2"];
const HOLD_COLORS = {
  "": "rgba(60,60,60,0.5)", front_front: "#e0202a", following: "#ff8c00", side: "#c000c0",
  too_close: "#d8b000", yield: "#00a0c0", stale_pose: "#000", camera: "#000", radio: "#000",
};
const DRIVE_PERIOD_MS = 100;

const view = $("view");
const screen = view.getContext("2d");
// what changes seldom (map, guard band, trees, routes) is drawn once into its own canvas
const layer = document.createElement("canvas");
const layerCtx = layer.getContext("2d");
let layerStale = true;
let ctx = screen;
const ui = {
  hello: null, state: null, image: null, routes: {}, tree: null, tracks: {}, crossings: [],
  start: null, goal: null, box: null, plotted: new Set(), pinned: new Set(),
};
// what a test or a benchmark reads: frames shown, frame latencies [ms]
window.consoleStats = { frames: 0, latencies: [], replies: [], states: 0 };

let socket = null;
let nextId = 1;
const pending = new Map();
let frameStamp = null;
let lastFrameWall = null;

function color(rid) { return COLORS[(ui.hello?.robots ?? []).indexOf(rid) % COLORS.length] ?? "#444"; }
function say(text, refused = false) {
  const line = $("message");
  line.textContent = text;
  line.className = refused ? "refused" : "";
}

// ------------------------------------------------------------------ socket
function connect() {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  socket = new WebSocket(`${scheme}://${location.host}/ws${token ? `?token=${encodeURIComponent(token)}` : ""}`);
  socket.binaryType = "blob";
  socket.onopen = () => { $("connection").textContent = "connected"; $("connection").className = "badge up"; };
  socket.onclose = () => {
    $("connection").textContent = "disconnected"; $("connection").className = "badge down";
    for (const resolve of pending.values()) resolve({ ok: false, reason: "disconnected" });
    pending.clear();
    setTimeout(connect, 1000);
  };
  socket.onmessage = (event) => {
    if (typeof event.data === "string") handle(JSON.parse(event.data));
    else showFrame(event.data);
  };
}

function send(message) {
  return new Promise((resolve) => {
    if (!socket || socket.readyState !== WebSocket.OPEN) { resolve({ ok: false, reason: "not connected" }); return; }
    const id = nextId++;
    pending.set(id, resolve);
    socket.send(JSON.stringify({ ...message, id }));
  });
}

async function command(message, done) {
  const reply = await send(message);
  window.consoleStats.replies.push(reply);
  if (!reply.ok) say(`${message.type} refused: ${reply.reason}`, true);
  else if (done) done(reply.result ?? {});
  return reply;
}

async function showFrame(blob) {
  const stamp = frameStamp;
  const bitmap = await createImageBitmap(blob);
  if (ui.image) ui.image.close();
  ui.image = bitmap;
  lastFrameWall = Date.now();
  window.consoleStats.frames += 1;
  if (stamp !== null) {
    window.consoleStats.latencies.push(Date.now() - stamp);
    if (window.consoleStats.latencies.length > 2000) window.consoleStats.latencies.shift();
  }
  draw();
}

function handle(message) {
  switch (message.type) {
    case "hello": setUp(message); break;
    case "state":
      ui.state = message;
      window.consoleStats.states += 1;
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
      $("plan-progress").max = message.max;
      $("plan-progress").value = message.count;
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
    case "reply": {
      const resolve = pending.get(message.id);
      if (resolve) { pending.delete(message.id); resolve(message); }
      else if (!message.ok) say(message.reason, true);
      break;
    }
    default: break;
  }
}

// ------------------------------------------------------------ set-up
function fillSelect(select, values, chosen) {
  const keep = chosen ?? select.value;
  select.innerHTML = "";
  for (const value of values) {
    const option = document.createElement("option");
    option.value = option.textContent = String(value);
    select.appendChild(option);
  }
  if (values.map(String).includes(String(keep))) select.value = String(keep);
}

function setUp(hello) {
  ui.hello = hello;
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
  if (hello.planner) {
    $("nodes").value = hello.planner.nodes;
    $("epsilon").value = hello.planner.epsilon_m;
    $("radius").value = hello.planner.radius_m;
    $("time-limit").value = hello.planner.time_limit_s ?? "";
  }
  if (hello.image_px) {
    view.width = hello.frame_width_px;
    view.height = Math.round(hello.image_px[1] * hello.frame_width_px / hello.image_px[0]);
  }
  const speed = hello.speed == null ? "max" : String(hello.speed);  // none sent: as fast as it runs
  if (![...$("speed").options].some((o) => o.value === speed)) $("speed").add(new Option(`${speed}x`, speed));
  $("speed").value = speed;
  const twin = hello.backend === "twin";
  $("twin").style.display = twin ? "" : "none";
  $("box-mode-label").style.display = twin ? "" : "none";
  $("plots").innerHTML = "";
  ui.plotted.clear();
  for (const rid of hello.plots ?? []) showPlot(rid, `/plots/${rid}.png?v=${Date.now()}`);
  $("robots").querySelector("tbody").innerHTML = "";
  $("fleet-tiles").innerHTML = "";
  ui.pinned.clear();
  listCrossings();
  if (hello.error) say(hello.error, true);
  attachLab(hello.lab === true);
  restyle();
  draw();
}

// ---------------------------------------------------------- geometry
$("plan-robot").addEventListener("change", () => { restyle(); draw(); });

function tableToPixels() {
  const h = ui.hello;
  if (h?.table_to_pixel) return h.table_to_pixel;
  // no calibration yet: the whole table over the whole image, y up
  const [w, t] = h?.table_m ?? [1.2, 0.8];
  const [iw, ih] = h?.image_px ?? [1280, 720];
  return [[iw / w, 0, 0], [0, -ih / t, ih], [0, 0, 1]];
}

function apply(m, [x, y]) {
  const d = m[2][0] * x + m[2][1] * y + m[2][2];
  return [(m[0][0] * x + m[0][1] * y + m[0][2]) / d, (m[1][0] * x + m[1][1] * y + m[1][2]) / d];
}

function invert(m) {
  const [a, b, c] = m[0], [d, e, f] = m[1], [g, h, i] = m[2];
  const A = e * i - f * h, B = -(d * i - f * g), C = d * h - e * g;
  const det = a * A + b * B + c * C;
  return [
    [A / det, -(b * i - c * h) / det, (b * f - c * e) / det],
    [B / det, (a * i - c * g) / det, -(a * f - c * d) / det],
    [C / det, -(a * h - b * g) / det, (a * e - b * d) / det],
  ];
}

// The camera's lens (OpenCV's model), as the stack's: undistorted pixels -> delivered ones.
function distort([u, v]) {
  const lens = ui.hello?.lens;
  if (!lens) return [u, v];
  const [fx, fy, cx, cy] = lens.k, [k1, k2, p1, p2, k3] = lens.dist;
  const x = (u - cx) / fx, y = (v - cy) / fy, r2 = x * x + y * y;
  const radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  return [
    (x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)) * fx + cx,
    (y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y) * fy + cy,
  ];
}

// Its inverse, by the fixed-point iteration OpenCV uses (a click needs no better than 0.01 px).
function undistort([u, v]) {
  const lens = ui.hello?.lens;
  if (!lens) return [u, v];
  const [fx, fy, cx, cy] = lens.k, [k1, k2, p1, p2, k3] = lens.dist;
  const xd = (u - cx) / fx, yd = (v - cy) / fy;
  let x = xd, y = yd;
  for (let k = 0; k < 30; k++) {
    const r2 = x * x + y * y, radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
    x = (xd - 2 * p1 * x * y - p2 * (r2 + 2 * x * x)) / radial;
    y = (yd - p1 * (r2 + 2 * y * y) - 2 * p2 * x * y) / radial;
  }
  return [x * fx + cx, y * fy + cy];
}

function scale() { return view.width / (ui.hello?.image_px?.[0] ?? view.width); }
function toCanvas(point) { const [u, v] = distort(apply(tableToPixels(), point)); return [u * scale(), v * scale()]; }
function toTable(cx, cy) { return apply(invert(tableToPixels()), undistort([cx / scale(), cy / scale()])); }

// Through a distorting lens a straight line on the table is a curve in the frame: long
// segments are drawn through points 1 cm apart.
function bent(points, closed) {
  if (!ui.hello?.lens) return points;
  const out = [];
  const ends = closed ? [...points, points[0]] : points;
  for (let k = 0; k + 1 < ends.length; k++) {
    const [ax, ay] = ends[k], [bx, by] = ends[k + 1];
    const pieces = Math.max(1, Math.ceil(Math.hypot(bx - ax, by - ay) / 0.01));
    for (let j = 0; j < pieces; j++) out.push([ax + (bx - ax) * j / pieces, ay + (by - ay) * j / pieces]);
  }
  if (!closed) out.push(ends[ends.length - 1]);
  return out;
}

function eventTable(event) {
  const rect = view.getBoundingClientRect();
  return toTable((event.clientX - rect.left) * view.width / rect.width, (event.clientY - rect.top) * view.height / rect.height);
}

// ------------------------------------------------------------- drawing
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
function unpackTree(packed) {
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

function restyle() { layerStale = true; }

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

function draw() {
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
  const circles = h.circles;
  for (const robot of ui.state?.robots ?? []) {
    const [x, y, phi] = robot.pose;
    const c = Math.cos(phi), s = Math.sin(phi);
    const hold = HOLD_COLORS[robot.hold] ?? "#000";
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
  if (ui.start) dot(ui.start, 7, "#1060ff", "#fff");
  if (ui.goal) dot(ui.goal, 7, "#e01010", "#fff");
  if (ui.box?.to) {
    const [a, b] = [ui.box.from, ui.box.to];
    polyline([[a[0], a[1]], [b[0], a[1]], [b[0], b[1]], [a[0], b[1]]], "#000", 2, true, "rgba(30,30,30,0.5)");
  }
}

// ----------------------------------------------------------------- lab
/* The Lab panel: the lab server's queue (through this console, which holds the lab's token),
   polled every second; a running job can be watched: its camera frame, drawn over by the
   job itself, takes the view while the console's own table waits underneath. Only a console
   with a lab behind it (its hello says so) shows the panel: without one, the page asks
   nothing of the /lab routes. */
const LAB_POLL_MS = 1000;
const LAB_LIVE_MS = 250;
const ACTIVE_JOB = new Set(["queued", "checking", "running"]);
const lab = { attached: false, polling: false, watching: null, image: null, frame: 0 };
window.consoleStats.lab = { polls: 0, frames: 0 };

function attachLab(attached) {
  lab.attached = attached;
  $("lab").hidden = !attached;
  if (!attached && lab.watching !== null) stopWatching();
  if (attached && !lab.polling) pollLab();
}

async function labCall(path, options = {}) {
  try {
    const response = await fetch(path, options);
    const body = await response.json();
    return response.ok ? { ok: true, body } : { ok: false, status: response.status, error: body.error };
  } catch (error) {
    return { ok: false, status: 0, error: `the console did not answer (${error})` };
  }
}

async function pollLab() {
  lab.polling = true;
  const answer = await labCall("/lab/jobs");
  window.consoleStats.lab.polls += 1;
  if (!lab.attached) { lab.polling = false; return; }
  if (answer.ok) {
    listJobs(answer.body.jobs);
    const queued = answer.body.jobs.filter((job) => ACTIVE_JOB.has(job.state)).length;
    $("lab-status").textContent = `${answer.body.jobs.length} jobs, ${queued} waiting or running`;
    $("lab-status").className = "";
  } else {
    $("lab-status").textContent = `lab: ${answer.error}`;
    $("lab-status").className = "refused";
  }
  setTimeout(() => (lab.attached ? pollLab() : (lab.polling = false)), LAB_POLL_MS);
}

function jobCell(row, text, className = "") {
  const cell = document.createElement("td");
  cell.textContent = text;
  if (className) cell.className = className;
  row.appendChild(cell);
  return cell;
}

function listJobs(jobs) {
  const body = $("lab-jobs").querySelector("tbody");
  body.replaceChildren();
  for (const job of jobs) {
    const row = document.createElement("tr");
    row.dataset.job = job.id;
    jobCell(row, job.id);
    jobCell(row, job.user);
    jobCell(row, `${job.program} on ${job.scenario.split("/").pop()}`, "program").title = job.scenario;
    jobCell(row, job.state, `state-${job.state}`);
    jobCell(row, job.position === null || job.position === undefined ? "-" : String(job.position));
    jobCell(row, job.reason ?? "", "reason");
    const actions = jobCell(row, "");
    if (job.state === "running") {
      const watch = document.createElement("button");
      watch.textContent = lab.watching === job.id ? "watching" : "watch";
      watch.dataset.do = "watch";
      watch.addEventListener("click", () => watchJob(job.id));
      actions.appendChild(watch);
    }
    if (ACTIVE_JOB.has(job.state)) {
      const cancel = document.createElement("button");
      cancel.textContent = "cancel";
      cancel.dataset.do = "cancel";
      cancel.addEventListener("click", async () => {
        const answer = await labCall(`/lab/jobs/${encodeURIComponent(job.id)}/cancel`, { method: "POST" });
        say(answer.ok ? `lab job ${job.id}: cancel asked` : `cancel refused: ${answer.error}`, !answer.ok);
      });
      actions.appendChild(cancel);
    } else {
      const results = document.createElement("a");
      results.textContent = "results";
      results.href = `/lab/jobs/${encodeURIComponent(job.id)}/results${token ? `?token=${encodeURIComponent(token)}` : ""}`;
      results.setAttribute("download", `job-${job.id}.tar.gz`);
      actions.appendChild(results);
    }
    if (lab.watching === job.id && job.state !== "running") {
      say(`lab job ${job.id} ended: ${job.state}${job.reason ? `, ${job.reason}` : ""}`);
      stopWatching();
    }
    body.appendChild(row);
  }
}

function watchJob(id) {
  lab.watching = id;
  lab.frame = 0;
  $("lab-watching").hidden = false;
  $("lab-watch-text").textContent = `lab job ${id}: waiting for its first frame`;
  watchLive(id);
}

function stopWatching() {
  lab.watching = null;
  if (lab.image) { lab.image.close(); lab.image = null; }
  $("lab-watching").hidden = true;
  draw();
}
$("lab-unwatch").addEventListener("click", stopWatching);

async function watchLive(id) {
  while (lab.watching === id) {
    const answer = await labCall(`/lab/jobs/${encodeURIComponent(id)}/live`);
    if (lab.watching !== id) return;
    if (answer.ok) {
      if (answer.body.frame !== lab.frame) {
        const response = await fetch(`/lab/jobs/${encodeURIComponent(id)}/live.jpg`);
        if (response.ok && lab.watching === id) {
          const bitmap = await createImageBitmap(await response.blob());
          if (lab.image) lab.image.close();
          lab.image = bitmap;
          lab.frame = answer.body.frame;
          window.consoleStats.lab.frames += 1;
        }
      }
      const home = answer.body.robots.filter((robot) => robot.state === "done").length;
      $("lab-watch-text").textContent = `lab job ${id} live: t = ${fmt(answer.body.t_s, 1)} s, ` +
        `${home}/${answer.body.robots.length} robots home`;
      draw();
    }
    await new Promise((resolve) => setTimeout(resolve, LAB_LIVE_MS));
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

// --------------------------------------------------------------- state
function fmt(value, digits) { return value === null || value === undefined ? "-" : Number(value).toFixed(digits); }

function showLost(lost) {
  // A lost camera or coordinator: every robot was sent a stop; the operator reconnects here.
  const banner = $("lost");
  if (!lost) { banner.hidden = true; document.body.classList.remove("device-lost"); return; }
  $("lost-text").textContent = `${lost.what} lost at ${fmt(lost.t_s, 2)} s: ${lost.why}. ` +
    "Every robot was sent a stop.";
  banner.hidden = false;
  document.body.classList.add("device-lost");
}

$("reconnect").addEventListener("click", () => command({ type: "reconnect" }, () => say("devices open again")));

function showStale(age) {
  // The view is marked stale when no camera frame came for a second: the server's frames are
  // that old, or none reached this page (unless the twin is paused).
  const stale = $("stale");
  const unseen = lastFrameWall === null || ui.state?.paused ? null : (Date.now() - lastFrameWall) / 1000;
  const staleFor = Math.max(age ?? 0, unseen ?? 0) || null;
  if (staleFor !== null && staleFor > 1.0) {
    stale.textContent = `no camera frame for ${fmt(staleFor, 1)} s`;
    stale.hidden = false;
  } else {
    stale.hidden = true;
  }
}

const COMPACT = 16;
/* Past this many robots the motion section is compact: a tile per robot (its state in
   colour, its pose and hold in the tooltip) and the table lists only the robots pinned by a
   click and those that failed, so a swarm of a hundred stays readable and cheap to draw. */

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

function updateState(state) {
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
      row = document.createElement("tr");
      row.dataset.robot = robot.id;
      row.innerHTML = `<td style="color:${color(robot.id)};font-weight:700">${robot.id}</td><td class="state"></td>` +
        `<td class="pose"></td><td class="speed"></td><td class="battery"></td><td class="radio"></td>` +
        `<td class="actions"><div><button data-do="start">start</button><button data-do="stop">stop</button>` +
        `<button data-do="override">override</button><button data-do="battery">battery</button></div></td>`;
      row.querySelectorAll("button").forEach((button) =>
        button.addEventListener("click", () => command({ type: button.dataset.do, robot: robot.id })));
      body.appendChild(row);
    }
    const stateCell = row.querySelector(".state");
    const by = robot.hold_by.length ? ` by ${robot.hold_by.join(", ")}` : "";
    stateCell.textContent = robot.state + (robot.hold ? ` (${robot.hold.replace("_", " ")}${by})` : "");
    stateCell.title = robot.hold ? robot.hold_text : robot.reason;
    if (robot.reason) stateCell.textContent += `: ${robot.reason}`;
    stateCell.className = `state state-${robot.state}`;
    if (state.lost) {
      stateCell.textContent += ` (${state.lost.what} lost: stopped)`;
      stateCell.classList.add("lost");
    }
    const [x, y, phi] = robot.pose;
    row.querySelector(".pose").textContent = `${fmt(x, 3)}, ${fmt(y, 3)}, ${fmt(phi * 180 / Math.PI, 0)}`;
    // a number and its unit never part (NBSP) where the narrow table wraps a cell
    row.querySelector(".speed").textContent = `${fmt(robot.v_m_s * 1000, 0)}\u00a0mm/s, ${fmt(robot.w_rad_s, 2)}`;
    row.querySelector(".battery").textContent = robot.battery_v === null ? "-" : `${robot.battery_pct}\u00a0% (${fmt(robot.battery_v, 2)}\u00a0V)`;
    row.querySelector(".radio").textContent = robot.delivery === null || robot.delivery === undefined ? "-" : `${fmt(robot.delivery * 100, 0)}\u00a0%`;
  }
}

function listCrossings() {
  const list = $("crossings");
  list.innerHTML = "";
  const shown = ui.crossings.slice(0, COMPACT);  // a swarm's hundreds: the first, and a count
  for (const c of shown) {
    const item = document.createElement("li");
    item.textContent = `robots ${c.robots[0]} and ${c.robots[1]} ${c.kind === "cross" ? "cross" : "pass close"} at ` +
      `(${fmt(c.point_m[0], 3)}, ${fmt(c.point_m[1], 3)}) m`;
    list.appendChild(item);
  }
  if (ui.crossings.length > shown.length) {
    const more = document.createElement("li");
    more.textContent = `and ${ui.crossings.length - shown.length} more`;
    list.appendChild(more);
  }
}

function showPlot(rid, url) {
  let img = document.querySelector(`#plots img[data-robot="${rid}"]`);
  if (!img) {
    img = document.createElement("img");
    img.dataset.robot = rid;
    img.alt = `robot ${rid}: heading, position error, wheel speeds`;
    $("plots").appendChild(img);
  }
  img.src = url + (token ? `&token=${encodeURIComponent(token)}` : "");
  ui.plotted.add(rid);
}

// ------------------------------------------------------------ planning
function number(id) { const v = $(id).value; return v === "" ? null : Number(v); }

function setPoint(which, point) {
  ui[which] = point;
  $(`${which}-x`).value = point ? point[0].toFixed(3) : "";
  $(`${which}-y`).value = point ? point[1].toFixed(3) : "";
  draw();
}

for (const which of ["start", "goal"]) {
  for (const axis of ["x", "y"]) {
    $(`${which}-${axis}`).addEventListener("change", () => {
      const x = number(`${which}-x`), y = number(`${which}-y`);
      ui[which] = x === null || y === null ? null : [x, y];
      draw();
    });
  }
}

$("plan").addEventListener("click", async () => {
  if (!ui.goal) { say("click a goal on the table, or type its x and y", true); return; }
  $("plan-progress").value = 0;
  $("plan-result").textContent = "planning...";
  const message = {
    type: "plan", robot: Number($("plan-robot").value), goal: ui.goal, start: ui.start,
    planner: $("planner").value, nodes: number("nodes"), epsilon_m: number("epsilon"), radius_m: number("radius"),
    time_limit_s: number("time-limit"),
  };
  $("plan-cancel").disabled = false;
  $("plan-cancel").dataset.robot = String(message.robot);
  const reply = await command(message, (r) => {
    $("plan-progress").value = $("plan-progress").max;
    $("plan-result").textContent = `${r.solved ? "solved" : "NOT solved"}: route ${fmt(r.cost_m, 3)} m, ` +
      `${fmt(r.time_s * 1000, 1)} ms, ${r.nodes} nodes, ${r.iterations} iterations, ` +
      `last node ${fmt(r.goal_distance_m * 1000, 1)} mm from the goal`;
    say(`robot ${message.robot}: route planned`);
  });
  $("plan-cancel").disabled = true;
  if (!reply.ok) $("plan-result").textContent = reply.reason;
});

// the plan runs beside the loop: the robots keep driving and it can be cancelled
$("plan-cancel").addEventListener("click", () => command(
  { type: "cancel_plan", robot: Number($("plan-cancel").dataset.robot) },
  () => say(`robot ${$("plan-cancel").dataset.robot}: plan cancelled`),
));

$("plan-all").addEventListener("click", () => command({ type: "plan_all" }, (r) => {
  say(`planned robots ${r.planned.join(", ") || "none"}` + (r.crossings.length ? `; ${r.crossings.length} crossings` : ""));
}));

// -------------------------------------------------------------- motion
$("start-all").addEventListener("click", () => command({ type: "start_all" }, (r) => say(`started ${r.started.join(", ") || "none"}`)));
$("stop-all").addEventListener("click", () => command({ type: "stop_all" }, () => say("every robot stopped")));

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

setInterval(() => {
  if (held.size === 0) return;
  driving = true;
  const { v_m_s, w_rad_s } = wish();
  $("drive-state").textContent = `driving robot ${$("drive-robot").value}: ${fmt(v_m_s, 3)} m/s, ${fmt(w_rad_s, 1)} rad/s`;
  command({ type: "drive", robot: Number($("drive-robot").value), v_m_s, w_rad_s });
}, DRIVE_PERIOD_MS);

function typing(event) { return ["INPUT", "SELECT", "TEXTAREA"].includes(event.target.tagName); }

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

// ---------------------------------------------------------------- twin
$("pause").addEventListener("click", () => command({ type: "pause" }, () => say("paused")));
$("resume").addEventListener("click", () => command({ type: "resume" }, () => say("running")));
$("speed").addEventListener("change", () => {
  const value = $("speed").value;
  command({ type: "speed", speed: value === "max" ? "max" : Number(value) }, () => say(`speed ${value}`));
});
$("reset").addEventListener("click", () => command({ type: "reset" }, () => say("reset")));
$("survey").addEventListener("click", () => command({ type: "survey" }, (r) => say(`surveyed: ${r.obstacles} obstacles mapped`)));
$("scenario").addEventListener("change", () => command({ type: "scenario", name: $("scenario").value }, () => say(`scenario ${$("scenario").value}`)));

// ------------------------------------------------------------ the view
function clickMode() { return document.querySelector("input[name=click]:checked").value; }

view.addEventListener("mousemove", (event) => {
  const [x, y] = eventTable(event);
  $("cursor").textContent = `x ${x.toFixed(3)}, y ${y.toFixed(3)} m`;
  if (ui.box) { ui.box.to = [x, y]; draw(); }
});
view.addEventListener("mousedown", (event) => {
  view.focus();
  const point = eventTable(event);
  if (clickMode() === "box") ui.box = { from: point, to: null };
  else setPoint(clickMode(), point);
});
view.addEventListener("mouseup", (event) => {
  if (!ui.box) return;
  const a = ui.box.from, b = eventTable(event);
  ui.box = null;
  const size = [Math.abs(b[0] - a[0]), Math.abs(b[1] - a[1])];
  if (size[0] < 0.005 || size[1] < 0.005) { say("drag to give the box a size", true); draw(); return; }
  command({ type: "add_box", center_m: [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2], size_m: size },
    () => say("box laid on the table: press Survey to map it"));
  draw();
});

let shown = 0;
setInterval(() => {
  const frames = window.consoleStats.frames;
  $("fps").textContent = `${frames - shown} frames/s`;
  shown = frames;
}, 1000);
setInterval(() => showStale(ui.state?.frame_age_s), 250);

// what a test reads of the page
window.consoleView = {
  toCanvas,
  toTable,
  get hello() { return ui.hello; },
  get state() { return ui.state; },
  get routes() { return ui.routes; },
};

if (token) $("download").href = `/download?token=${encodeURIComponent(token)}`;
connect();

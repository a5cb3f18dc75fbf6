// The operator's buttons and the view's mouse: STOP ALL, start all, reconnect, the twin's
// pause, resume, speed, reset, survey and scenario; a click on the view sets the start or
// the goal, a drag in box mode lays a box.

import { $, say } from "./dom.js";
import { draw } from "./canvas.js";
import { eventTable } from "./geometry.js";
import { setPoint } from "./planning.js";
import { command } from "./socket.js";
import { ui } from "./store.js";

function clickMode() { return document.querySelector("input[name=click]:checked").value; }

function wireView() {
  const view = $("view");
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
}

// a hello's speed in the twin's speed list (one not listed is added)
export function showSpeed(speed) {
  const value = speed == null ? "max" : String(speed);  // none sent: as fast as it runs
  if (![...$("speed").options].some((o) => o.value === value)) $("speed").add(new Option(`${value}x`, value));
  $("speed").value = value;
}

export function wireControls() {
  $("start-all").addEventListener("click", () => command({ type: "start_all" }, (r) => say(`started ${r.started.join(", ") || "none"}`)));
  $("stop-all").addEventListener("click", () => command({ type: "stop_all" }, () => say("every robot stopped")));
  $("reconnect").addEventListener("click", () => command({ type: "reconnect" }, () => say("devices open again")));
  $("pause").addEventListener("click", () => command({ type: "pause" }, () => say("paused")));
  $("resume").addEventListener("click", () => command({ type: "resume" }, () => say("running")));
  $("speed").addEventListener("change", () => {
    const value = $("speed").value;
    command({ type: "speed", speed: value === "max" ? "max" : Number(value) }, () => say(`speed ${value}`));
  });
  $("reset").addEventListener("click", () => command({ type: "reset" }, () => say("reset")));
  $("survey").addEventListener("click", () => command({ type: "survey" }, (r) => say(`surveyed: ${r.obstacles} obstacles mapped`)));
  $("scenario").addEventListener("change", () => command({ type: "scenario", name: $("scenario").value }, () => say(`scenario ${$("scenario").value}`)));
  wireView();
}

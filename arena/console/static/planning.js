// The planning panel: a robot, its start and goal (clicked on the view or typed in metres),
// the planner's settings, Plan (with its progress and result), Cancel, Plan all, and the
// crossings of the routes planned.

import { $, fmt, number, say } from "./dom.js";
import { draw, restyle } from "./canvas.js";
import { COMPACT } from "./robots.js";
import { command } from "./socket.js";
import { ui } from "./store.js";

export function listCrossings() {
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

export function setPoint(which, point) {
  ui[which] = point;
  $(`${which}-x`).value = point ? point[0].toFixed(3) : "";
  $(`${which}-y`).value = point ? point[1].toFixed(3) : "";
  draw();
}

// a hello's planner settings in the fields
export function showPlanner(planner) {
  if (!planner) return;
  $("nodes").value = planner.nodes;
  $("epsilon").value = planner.epsilon_m;
  $("radius").value = planner.radius_m;
  $("time-limit").value = planner.time_limit_s ?? "";
}

// a plan's tree as it grows
export function showProgress(tree) {
  $("plan-progress").max = tree.max;
  $("plan-progress").value = tree.count;
}

async function plan() {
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
}

export function wirePlanning() {
  $("plan-robot").addEventListener("change", () => { restyle(); draw(); });
  for (const which of ["start", "goal"]) {
    for (const axis of ["x", "y"]) {
      $(`${which}-${axis}`).addEventListener("change", () => {
        const x = number(`${which}-x`), y = number(`${which}-y`);
        ui[which] = x === null || y === null ? null : [x, y];
        draw();
      });
    }
  }
  $("plan").addEventListener("click", plan);
  // the plan runs beside the loop: the robots keep driving and it can be cancelled
  $("plan-cancel").addEventListener("click", () => command(
    { type: "cancel_plan", robot: Number($("plan-cancel").dataset.robot) },
    () => say(`robot ${$("plan-cancel").dataset.robot}: plan cancelled`),
  ));
  $("plan-all").addEventListener("click", () => command({ type: "plan_all" }, (r) => {
    say(`planned robots ${r.planned.join(", ") || "none"}` + (r.crossings.length ? `; ${r.crossings.length} crossings` : ""));
  }));
}

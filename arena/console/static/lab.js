/* The Lab panel: the lab server's queue (through this console, which holds the lab's token),
   polled every second; a running job can be watched: its camera frame, drawn over by the
   job itself, takes the view while the console's own table waits underneath. Only a console
   with a lab behind it (its hello says so) shows the panel: without one, the page asks
   nothing of the /lab routes. */

import { $, fmt, say, withToken } from "./dom.js";
import { draw } from "./canvas.js";
import { lab, stats } from "./store.js";

const LAB_POLL_MS = 1000;
const LAB_LIVE_MS = 250;
const ACTIVE_JOB = new Set(["queued", "checking", "running"]);

export function attachLab(attached) {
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
  stats.lab.polls += 1;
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

function jobActions(job) {
  const actions = [];
  if (job.state === "running") {
    const watch = document.createElement("button");
    watch.textContent = lab.watching === job.id ? "watching" : "watch";
    watch.dataset.do = "watch";
    watch.addEventListener("click", () => watchJob(job.id));
    actions.push(watch);
  }
  if (ACTIVE_JOB.has(job.state)) {
    const cancel = document.createElement("button");
    cancel.textContent = "cancel";
    cancel.dataset.do = "cancel";
    cancel.addEventListener("click", async () => {
      const answer = await labCall(`/lab/jobs/${encodeURIComponent(job.id)}/cancel`, { method: "POST" });
      say(answer.ok ? `lab job ${job.id}: cancel asked` : `cancel refused: ${answer.error}`, !answer.ok);
    });
    actions.push(cancel);
  } else {
    const results = document.createElement("a");
    results.textContent = "results";
    results.href = withToken(`/lab/jobs/${encodeURIComponent(job.id)}/results`);
    results.setAttribute("download", `job-${job.id}.tar.gz`);
    actions.push(results);
  }
  return actions;
}

/* A queued job's place and, from the lab's forecast, when it should start (to the minute:
   the rows are built again only when what they show changed). */
function place(job) {
  if (job.position === null || job.position === undefined) return "-";
  if (job.waiting_for) return `${job.position}, no table takes it`;
  if (job.eta_s === null || job.eta_s === undefined) return String(job.position);
  const wait = job.eta_s < 60 ? "under a minute" : `about ${Math.round(job.eta_s / 60)} min`;
  return `${job.position}, starts in ${wait}`;
}

let listed = "";

function listJobs(jobs) {
  // the rows are built again only when what they show changed: a button clicked stays in place
  const shown = jobs.map((job) => ({ ...job, eta_s: null, place: place(job) }));
  const seen = JSON.stringify([shown, lab.watching]);
  if (seen === listed) return;
  listed = seen;
  const body = $("lab-jobs").querySelector("tbody");
  body.replaceChildren();
  for (const job of shown) {
    const row = document.createElement("tr");
    row.dataset.job = job.id;
    jobCell(row, job.id);
    jobCell(row, job.user);
    jobCell(row, `${job.program} on ${job.scenario.split("/").pop()}`, "program").title = job.scenario;
    jobCell(row, job.state, `state-${job.state}`);
    jobCell(row, job.place, "place").title = job.waiting_for ?? "";
    jobCell(row, job.reason ?? "", "reason");
    jobCell(row, "").append(...jobActions(job));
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
          stats.lab.frames += 1;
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

export function wireLab() { $("lab-unwatch").addEventListener("click", stopWatching); }

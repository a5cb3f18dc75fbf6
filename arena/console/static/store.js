// What the page knows: the last hello and state, routes, trees and tracks, the clicked points,
// the hold reasons' colours (from the hello: the page knows no reason by name), and what a
// test or a benchmark reads.

const COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2"];
const FREE = "rgba(60,60,60,0.5)";  // a robot no rule holds
const UNKNOWN_HOLD = "#000";

export const ui = {
  hello: null, state: null, image: null, routes: {}, tree: null, tracks: {}, crossings: [],
  start: null, goal: null, box: null, plotted: new Set(), pinned: new Set(), holdColours: new Map(),
  lastFrameWall: null,
};

// The Lab panel's view of a job: the view shows its frame while one is watched.
export const lab = { attached: false, polling: false, watching: null, image: null, frame: 0 };

// what a test or a benchmark reads: frames shown, frame latencies [ms], replies, states
export const stats = { frames: 0, latencies: [], replies: [], states: 0, lab: { polls: 0, frames: 0 } };
window.consoleStats = stats;

export function color(rid) { return COLORS[(ui.hello?.robots ?? []).indexOf(rid) % COLORS.length] ?? "#444"; }

// the hello's reasons, each as its safety filter declares it
export function learnHolds(reasons) {
  ui.holdColours = new Map((reasons ?? []).map((kind) => [kind.name, kind.colour]));
}

export function holdColour(name) { return name ? ui.holdColours.get(name) ?? UNKNOWN_HOLD : FREE; }

// The results panel: each robot's plots once it has reached its goal, and the run folder's
// download (both under the page's token, where it has one).

import { $, withToken } from "./dom.js";
import { ui } from "./store.js";

export function showPlot(rid, url) {
  let img = document.querySelector(`#plots img[data-robot="${rid}"]`);
  if (!img) {
    img = document.createElement("img");
    img.dataset.robot = rid;
    img.alt = `robot ${rid}: heading, position error, wheel speeds`;
    $("plots").appendChild(img);
  }
  img.src = withToken(url);
  ui.plotted.add(rid);
}

// a hello's plots: those of the robots done so far
export function showPlots(plots) {
  $("plots").innerHTML = "";
  ui.plotted.clear();
  for (const rid of plots ?? []) showPlot(rid, `/plots/${rid}.png?v=${Date.now()}`);
}

export function wireResults() { $("download").href = withToken("/download"); }

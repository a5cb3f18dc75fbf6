// Table metres <-> canvas pixels: the calibration's homography, the camera's lens, and the
// canvas's scale to the delivered frame.

import { ui } from "./store.js";

const view = document.getElementById("view");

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
export function toCanvas(point) { const [u, v] = distort(apply(tableToPixels(), point)); return [u * scale(), v * scale()]; }
export function toTable(cx, cy) { return apply(invert(tableToPixels()), undistort([cx / scale(), cy / scale()])); }

// Through a distorting lens a straight line on the table is a curve in the frame: long
// segments are drawn through points 1 cm apart.
export function bent(points, closed) {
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

// the table point under a mouse event on the view
export function eventTable(event) {
  const rect = view.getBoundingClientRect();
  return toTable((event.clientX - rect.left) * view.width / rect.width, (event.clientY - rect.top) * view.height / rect.height);
}

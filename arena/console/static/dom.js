// The page's small helpers: elements by id, the message line, numbers shown and read.

export const $ = (id) => document.getElementById(id);
export const token = new URLSearchParams(location.search).get("token");

export function say(text, refused = false) {
  const line = $("message");
  line.textContent = text;
  line.className = refused ? "refused" : "";
}

export function fmt(value, digits) { return value === null || value === undefined ? "-" : Number(value).toFixed(digits); }

export function number(id) { const v = $(id).value; return v === "" ? null : Number(v); }

export function fillSelect(select, values, chosen) {
  const keep = chosen ?? select.value;
  select.innerHTML = "";
  for (const value of values) {
    const option = document.createElement("option");
    option.value = option.textContent = String(value);
    select.appendChild(option);
  }
  if (values.map(String).includes(String(keep))) select.value = String(keep);
}

// a URL of this console with the page's token, where it has one (an image, a download)
export function withToken(url) {
  if (!token) return url;
  return `${url}${url.includes("?") ? "&" : "?"}token=${encodeURIComponent(token)}`;
}

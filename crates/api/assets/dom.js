// DOM helpers.

export const $ = (id) => document.getElementById(id);

// el("td", {class: "num", text: "3", "data-x": "1"}, [children]).
export function el(tag, attrs, children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (k === "text") e.textContent = v; else if (k === "class") e.className = v; else e.setAttribute(k, v);
  }
  for (const c of children || []) e.append(c);
  return e;
}

// Copies uPlot from node_modules (installed by `npm ci` at the version and sha512 of
// package-lock.json) into crates/api/assets/vendor/, where cspm serve embeds it.
//
//   npm run vendor-uplot            # after `npm ci`; refresh: see the vendor README
//   node vendor-uplot.js --check    # exit 1 if the vendored copy differs
"use strict";
const fs = require("fs");
const path = require("path");

const pkg = path.join(__dirname, "node_modules", "uplot");
const vendor = path.join(__dirname, "..", "..", "crates", "api", "assets", "vendor");
// npm package path -> vendored name
const FILES = [
  ["dist/uPlot.iife.min.js", "uPlot.iife.min.js"],
  ["dist/uPlot.min.css", "uPlot.min.css"],
  ["LICENSE", "uPlot.LICENSE"],
];

const check = process.argv.includes("--check");
const version = JSON.parse(fs.readFileSync(path.join(pkg, "package.json"), "utf8")).version;
let differ = 0;
for (const [from, to] of FILES) {
  const src = fs.readFileSync(path.join(pkg, from));
  const dst = path.join(vendor, to);
  const same = fs.existsSync(dst) && Buffer.compare(src, fs.readFileSync(dst)) === 0;
  if (check) {
    if (!same) differ++;
    console.log(`${same ? "same" : "DIFFERS"} ${to} (uplot ${version} ${from})`);
  } else {
    fs.writeFileSync(dst, src);
    console.log(`${same ? "unchanged" : "wrote"} ${to} from uplot ${version} ${from}`);
  }
}
if (!check) console.log(`now set the version in crates/api/assets/vendor/README.md to ${version}`);
process.exit(differ ? 1 : 0);

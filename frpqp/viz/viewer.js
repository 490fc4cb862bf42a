(function () {
"use strict";
var DATA = JSON.parse(document.getElementById("frpqp-data").textContent);
var N = DATA.n, D = DATA.dim, S = DATA.samples;
var PALETTE = ["#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b",
  "#e377c2", "#17becf", "#bcbd22", "#7f7f7f", "#d62728"];
var MANY = N > 1000, HUES = 24;  // thousands of vehicles: HUES colours, dots written as pixels
function colour(i) {
  if (N <= PALETTE.length) return PALETTE[i];
  return "hsl(" + (((MANY ? i % HUES : i) * 137.508) % 360).toFixed(1) + ",65%,45%)";
}
function $(id) { return document.getElementById(id); }
function fmt(x, d) { return x === null || x === undefined ? "\u2014" : (+x).toFixed(d === undefined ? 3 : d); }
function num(x) { return String(+(+x).toPrecision(6)); }

// ---- exact evaluation: Legendre series in x = 2 t / T - 1 (three-term recurrence)
var clips = DATA.clips.map(function (c) {
  var t0 = 0, segs = c.segments.map(function (s) {
    var m = s.coef[0][0].length, flat = new Float64Array(N * D * m);
    for (var i = 0; i < N; i++) {
      for (var d = 0; d < D; d++) for (var k = 0; k < m; k++) flat[(i * D + d) * m + k] = s.coef[i][d][k];
    }
    var g = {src: s, T: s.T, m: m, c: flat, t0: t0};
    t0 += s.T;
    return g;
  });
  return {label: c.label, segs: segs, T: t0};
});
var P = new Float64Array(64);
function locate(clip, t) {  // the segment (edge of a sequence) that holds time t of the clip
  var segs = clip.segs;
  for (var k = 0; k < segs.length - 1; k++) if (t <= segs[k].t0 + segs[k].T) return k;
  return segs.length - 1;
}
function evalSeg(seg, tl, out) {  // out[i * D + d] = sum_k c[i, d, k] P_k(x)
  var x = 2.0 * tl / seg.T - 1.0, m = seg.m, c = seg.c;
  if (x < -1.0) x = -1.0;
  if (x > 1.0) x = 1.0;
  if (P.length < m) P = new Float64Array(m);
  P[0] = 1.0;
  if (m > 1) P[1] = x;
  for (var k = 2; k < m; k++) P[k] = (P[k - 1] * x * (2 * k - 1) - P[k - 2] * (k - 1)) / k;
  for (var j = 0; j < N * D; j++) {
    var acc = 0.0, b = j * m;
    for (var q = 0; q < m; q++) acc += P[q] * c[b + q];
    out[j] = acc;
  }
  return out;
}
function separation(pos, i, j, ell) {  // ||(p_i - p_j) / ellipsoid||
  var s = 0;
  for (var d = 0; d < D; d++) {
    var z = (pos[i * D + d] - pos[j * D + d]) / (ell ? ell[d] : 1);
    s += z * z;
  }
  return Math.sqrt(s);
}
function closestBrute(pos, ell) {
  var best = Infinity, bi = -1, bj = -1;
  for (var i = 0; i < N; i++) {
    for (var j = i + 1; j < N; j++) {
      var s = separation(pos, i, j, ell);
      if (s < best) { best = s; bi = i; bj = j; }
    }
  }
  return bi < 0 ? null : {pair: [bi, bj], distance: best};
}
// The exact closest pair in O(N) expected, and O(N) light work a frame while playing.
// A grid pass bins the vehicles in cells c wide (in the ellipsoid's scaled coordinates; cells
// hashed into about 2 N buckets) and measures every pair in neighbouring cells, keeping those
// within c: a pair closer than c always lies in neighbouring cells, so a best distance <= c is
// the minimum over all pairs (otherwise c grows to it and the pass repeats). The pairs kept
// (within R = c) serve the next frames as a neighbour list: a pair not in it was farther than R
// and has come at most 2 delta nearer, delta the largest move of a vehicle since, so the list's
// minimum is the minimum over all pairs while it is at most R - 2 delta. Then a new pass.
var HB = 1;
while (HB < 2 * N) HB *= 2;
var GRIDBUF = {q: new Float64Array(N * 3), cx: new Int32Array(N * 3), bucket: new Int32Array(N),
  order: new Int32Array(N), start: new Int32Array(HB + 1), fill: new Int32Array(HB)};
function cellHash(x, y, z) { return (Math.imul(x, 73856093) ^ Math.imul(y, 19349663) ^ Math.imul(z, 83492791)) & (HB - 1); }
function newNeighbours() { return {R: 0, base: new Float64Array(N * 3), pairs: new Int32Array(16 * N), count: 0, hint: 0}; }
function gridPass(q, c, nb) {  // every pair within c: into nb.pairs; returns the closest one found
  var G = GRIDBUF, cx = G.cx, bucket = G.bucket, order = G.order, start = G.start, fill = G.fill, i, k;
  var lo3 = [Infinity, Infinity, Infinity];
  for (i = 0; i < 3 * N; i++) if (q[i] < lo3[i % 3]) lo3[i % 3] = q[i];
  for (k = 0; k <= HB; k++) start[k] = 0;
  for (i = 0; i < N; i++) {
    var a0 = Math.floor((q[i * 3] - lo3[0]) / c), a1 = Math.floor((q[i * 3 + 1] - lo3[1]) / c);
    var a2 = Math.floor((q[i * 3 + 2] - lo3[2]) / c), h = cellHash(a0, a1, a2);
    cx[i * 3] = a0;
    cx[i * 3 + 1] = a1;
    cx[i * 3 + 2] = a2;
    bucket[i] = h;
    start[h + 1]++;
  }
  for (k = 0; k < HB; k++) start[k + 1] += start[k];
  for (k = 0; k < HB; k++) fill[k] = start[k];
  for (i = 0; i < N; i++) order[fill[bucket[i]]++] = i;
  var best = Infinity, bi = -1, bj = -1, r1 = D > 1 ? 1 : 0, r2 = D > 2 ? 1 : 0, c2 = c * c, count = 0;
  for (i = 0; i < N; i++) {
    var x0 = cx[i * 3], y0 = cx[i * 3 + 1], z0 = cx[i * 3 + 2], qx = q[i * 3], qy = q[i * 3 + 1], qz = q[i * 3 + 2];
    for (var dz = -r2; dz <= r2; dz++) {
      for (var dy = -r1; dy <= r1; dy++) {
        for (var dx = -1; dx <= 1; dx++) {
          var hb = cellHash(x0 + dx, y0 + dy, z0 + dz), end = start[hb + 1];
          for (var m = start[hb]; m < end; m++) {
            var j = order[m];
            if (j <= i || cx[j * 3] - x0 !== dx || cx[j * 3 + 1] - y0 !== dy || cx[j * 3 + 2] - z0 !== dz) continue;
            var e0 = qx - q[j * 3], e1 = qy - q[j * 3 + 1], e2 = qz - q[j * 3 + 2], s2 = e0 * e0 + e1 * e1 + e2 * e2;
            if (s2 < best) { best = s2; bi = i; bj = j; }
            if (s2 <= c2) {
              if (2 * count + 2 > nb.pairs.length) {
                var grown = new Int32Array(2 * nb.pairs.length);
                grown.set(nb.pairs);
                nb.pairs = grown;
              }
              nb.pairs[2 * count] = i;
              nb.pairs[2 * count + 1] = j;
              count++;
            }
          }
        }
      }
    }
  }
  nb.count = count;
  return {bi: bi, bj: bj, d: Math.sqrt(best)};
}
var FRAME_NB = newNeighbours(), CHART_NB = newNeighbours();  // the frame's and the chart's lists
function closest(pos, ell, nb) {
  if (N <= 64) return closestBrute(pos, ell);
  nb = nb || newNeighbours();
  var q = GRIDBUF.q, i, d, k, lo3 = [Infinity, Infinity, Infinity], hi3 = [-Infinity, -Infinity, -Infinity];
  for (i = 0; i < N; i++) {
    for (d = 0; d < 3; d++) {
      var v = d < D ? pos[i * D + d] / (ell ? ell[d] : 1) : 0;
      q[i * 3 + d] = v;
      if (v < lo3[d]) lo3[d] = v;
      if (v > hi3[d]) hi3[d] = v;
    }
  }
  if (nb.R > 0 && nb.ell === ell) {  // the neighbour list, while it holds the minimum
    var moved = 0, best = Infinity, bi = -1, bj = -1, P2 = nb.pairs, base = nb.base;
    for (i = 0; i < 3 * N; i += 3) {
      var m0 = q[i] - base[i], m1 = q[i + 1] - base[i + 1], m2 = q[i + 2] - base[i + 2], mv = m0 * m0 + m1 * m1 + m2 * m2;
      if (mv > moved) moved = mv;
    }
    moved = Math.sqrt(moved);
    for (k = 0; k < nb.count; k++) {
      var a = 3 * P2[2 * k], b = 3 * P2[2 * k + 1];
      var e0 = q[a] - q[b], e1 = q[a + 1] - q[b + 1], e2 = q[a + 2] - q[b + 2], s2 = e0 * e0 + e1 * e1 + e2 * e2;
      if (s2 < best) { best = s2; bi = a / 3; bj = b / 3; }
    }
    if (bi >= 0 && Math.sqrt(best) <= nb.R - 2 * moved) {
      nb.hint = Math.sqrt(best);
      return {pair: [bi, bj], distance: separation(pos, bi, bj, ell)};
    }
  }
  var vol = 1;
  for (d = 0; d < D; d++) vol *= Math.max(hi3[d] - lo3[d], 1e-12);
  var c = nb.hint > 0 ? nb.hint * 1.6 : Math.pow(vol / N, 1 / D);
  for (d = 0; d < D; d++) c = Math.max(c, (hi3[d] - lo3[d]) / 1e9);  // cell indices stay well inside int32
  for (var pass = 0; pass < 80; pass++) {
    var r = gridPass(q, c, nb);
    if (r.bi >= 0 && r.d <= c) {
      nb.R = c;
      nb.ell = ell;
      nb.base.set(q);
      nb.hint = r.d;
      return {pair: [r.bi, r.bj], distance: separation(pos, r.bi, r.bj, ell)};
    }
    c = r.bi >= 0 ? Math.max(r.d * 1.6, c * 1.01) : 2 * c;  // r.d bounds the minimum: the next pass is exact
  }
  return closestBrute(pos, ell);
}
// samples: paths, trails, chart and the bounding box; never the drawn vehicles
clips.forEach(function (clip) {
  var ts = [], pts = [], tmp = new Float64Array(N * D);
  clip.segs.forEach(function (seg, k) {
    for (var s = (k === 0 ? 0 : 1); s <= S; s++) {
      var tl = seg.T * s / S;
      ts.push(seg.t0 + tl);
      pts.push(Float64Array.from(evalSeg(seg, tl, tmp)));
    }
  });
  clip.ts = ts;
  clip.pts = pts;
});
function chartOf(clip) {
  if (clip.chart) return clip.chart;
  var stride = N > 64 ? 1 : Math.max(1, Math.ceil(clip.ts.length * N * N / 4e7)), ct = [], cd = [];
  for (var s = 0; s < clip.ts.length; s += stride) {
    var seg = clip.segs[locate(clip, clip.ts[s])], r = closest(clip.pts[s], seg.src.ellipsoid, CHART_NB);
    ct.push(clip.ts[s]);
    cd.push(r ? r.distance : NaN);
  }
  clip.chart = {t: ct, d: cd};
  return clip.chart;
}
function indexAt(clip, t) {  // first sample at or after t
  var k = 0;
  while (k < clip.ts.length - 1 && clip.ts[k] < t - 1e-12 * clip.T) k++;
  return k;
}

// ---- scene bounds
function vec3(a) { return [a[0], a.length > 1 ? a[1] : 0, a.length > 2 ? a[2] : 0]; }
var lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity], maxEps = 0;
clips.forEach(function (clip) {
  clip.pts.forEach(function (p) {
    for (var i = 0; i < N; i++) {
      for (var d = 0; d < D; d++) {
        var v = p[i * D + d];
        if (v < lo[d]) lo[d] = v;
        if (v > hi[d]) hi[d] = v;
      }
    }
  });
  clip.segs.forEach(function (s) {
    var ell = s.src.ellipsoid;
    maxEps = Math.max(maxEps, (s.src.eps || 0) * (ell ? Math.max.apply(null, ell) : 1));
  });
});
for (var d0 = D; d0 < 3; d0++) { lo[d0] = 0; hi[d0] = 0; }
(function () {  // margins, then regions and obstacles clipped to a generous box
  var pad = maxEps / 2, size = 0, d;
  for (d = 0; d < D; d++) { lo[d] -= pad; hi[d] += pad; size = Math.max(size, hi[d] - lo[d]); }
  if (!(size > 0)) size = 1;
  var glo = lo.map(function (v, d) { return d < D ? v - size : 0; });
  var ghi = hi.map(function (v, d) { return d < D ? v + size : 0; });
  function add(p) {
    for (var d = 0; d < D; d++) {
      var v = Math.min(Math.max(p[d], glo[d]), ghi[d]);
      lo[d] = Math.min(lo[d], v);
      hi[d] = Math.max(hi[d], v);
    }
  }
  clips.forEach(function (clip) {
    clip.segs.forEach(function (s) {
      s.src.regions.forEach(function (r) { add(r.lower); add(r.upper); });
      s.src.obstacles.forEach(function (o) {
        var a = [], b = [];
        for (var d = 0; d < D; d++) {
          var c = d < o.center.length ? o.center[d] : (lo[d] + hi[d]) / 2;
          a.push(c - o.radius);
          b.push(c + o.radius);
        }
        add(a);
        add(b);
      });
    });
  });
})();
var CEN = [0, 1, 2].map(function (d) { return (lo[d] + hi[d]) / 2; });
var RAD = Math.max(1e-9, 0.5 * Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]));
var ZLO = D === 3 ? lo[2] : 0, ZHI = D === 3 ? hi[2] : 0;
if (D === 3 && ZHI - ZLO < 0.2 * RAD) { ZLO -= 0.2 * RAD; ZHI += 0.2 * RAD; }

// ---- view state and projection (z up; yaw about z, pitch = elevation of the eye)
var DEF = D === 3 ? {yaw: -0.6, pitch: 0.45, persp: true} : {yaw: 0, pitch: Math.PI / 2, persp: false};
var view = {yaw: DEF.yaw, pitch: DEF.pitch, zoom: 1, persp: DEF.persp};
$("o-persp").checked = view.persp;
if (N > 50) $("o-paths").checked = false;
if (MANY) $("o-safety").checked = false;  // thousands of ellipses a frame: on request
if (N > 1000) $("o-trails").checked = false;
var canvas = $("view"), ctx = canvas.getContext("2d"), W = 0, H = 0, SC = 1, CX = 0, CY = 0, R = {};
function setupView() {
  var cu = Math.cos(view.yaw), su = Math.sin(view.yaw), cp = Math.cos(view.pitch), sp = Math.sin(view.pitch);
  R.u = [cu, su, 0];               // screen right
  R.v = [-su * sp, cu * sp, cp];   // screen up
  R.w = [su * cp, -cu * cp, sp];   // towards the eye
  var bar = $("controls").offsetHeight + 20;
  CX = W / 2;
  CY = Math.max(60, (H - bar) / 2);
  SC = (D === 3 ? 0.52 : 0.46) * Math.min(W, H - bar) / RAD * view.zoom;
}
function project(p) {  // [x, y, z] -> [screen x, screen y, depth, metres to pixels]
  var x = p[0] - CEN[0], y = p[1] - CEN[1], z = p[2] - CEN[2];
  var u = R.u[0] * x + R.u[1] * y, v = R.v[0] * x + R.v[1] * y + R.v[2] * z;
  var w = R.w[0] * x + R.w[1] * y + R.w[2] * z, s = SC;
  if (view.persp) {
    var dc = 3.2 * RAD;
    s = SC * dc / Math.max(dc - w, 0.2 * RAD);
  }
  return [CX + u * s, CY - v * s, w, s];
}
function pt(pos, i) { return [pos[i * D], D > 1 ? pos[i * D + 1] : 0, D > 2 ? pos[i * D + 2] : 0]; }
function resize() {
  var dpr = window.devicePixelRatio || 1, ch = $("chart");
  W = window.innerWidth;
  H = window.innerHeight;
  canvas.width = Math.round(W * dpr);
  canvas.height = Math.round(H * dpr);
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  $("chartbox").style.bottom = ($("controls").offsetHeight + 16) + "px";
  ch.width = Math.round(300 * dpr);
  ch.height = Math.round(110 * dpr);
  ch.getContext("2d").setTransform(dpr, 0, 0, dpr, 0, 0);
}

// ---- drawing helpers
function line(a, b) { ctx.beginPath(); ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]); ctx.stroke(); }
function poly(ps, close) {
  ctx.beginPath();
  for (var k = 0; k < ps.length; k++) {
    if (k) ctx.lineTo(ps[k][0], ps[k][1]);
    else ctx.moveTo(ps[k][0], ps[k][1]);
  }
  if (close) ctx.closePath();
}
function niceStep(x) {
  var e = Math.pow(10, Math.floor(Math.log10(x))), f = x / e;
  return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * e;
}
var GRID = niceStep((D === 1 ? hi[0] - lo[0] : Math.max(hi[0] - lo[0], hi[1] - lo[1])) / 8 || 1);
function drawGrid() {
  ctx.lineWidth = 1;
  ctx.strokeStyle = "rgba(0,0,0,0.08)";
  if (D === 1) {
    var st1 = GRID;
    ctx.strokeStyle = "rgba(0,0,0,0.35)";
    line(project([lo[0], 0, 0]), project([hi[0], 0, 0]));
    ctx.fillStyle = "#777";
    ctx.font = "11px sans-serif";
    ctx.textAlign = "center";
    for (var x1 = Math.ceil(lo[0] / st1) * st1; x1 <= hi[0]; x1 += st1) {
      var q = project([x1, 0, 0]);
      line([q[0], q[1] - 4], [q[0], q[1] + 4]);
      ctx.fillText(num(x1), q[0], q[1] + 16);
    }
    return;
  }
  var z = D === 3 ? ZLO : 0, st = GRID;
  var x0 = Math.floor(lo[0] / st) * st, x9 = Math.ceil(hi[0] / st) * st;
  var y0 = Math.floor(lo[1] / st) * st, y9 = Math.ceil(hi[1] / st) * st;
  for (var x = x0; x <= x9 + 1e-9 * st; x += st) line(project([x, y0, z]), project([x, y9, z]));
  for (var y = y0; y <= y9 + 1e-9 * st; y += st) line(project([x0, y, z]), project([x9, y, z]));
}
function drawTriad() {
  var o = [48, H - $("controls").offsetHeight - 40], names = ["x", "y", "z"], cols = ["#c33", "#393", "#33c"];
  ctx.font = "11px sans-serif";
  ctx.textAlign = "center";
  ctx.lineWidth = 2;
  for (var d = 0; d < D; d++) {
    var u = R.u[d], v = R.v[d], b = [o[0] + 28 * u, o[1] - 28 * v];
    ctx.strokeStyle = cols[d];
    line(o, b);
    ctx.fillStyle = cols[d];
    ctx.fillText(names[d], b[0] + 8 * u, b[1] - 8 * v + 4);
  }
}
function hull(ps) {  // convex hull (monotone chain) of screen points
  ps = ps.slice().sort(function (a, b) { return a[0] - b[0] || a[1] - b[1]; });
  function cross(o, a, b) { return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]); }
  function half(list, from, to, step) {
    var out = [];
    for (var k = from; k !== to; k += step) {
      while (out.length >= 2 && cross(out[out.length - 2], out[out.length - 1], list[k]) <= 0) out.pop();
      out.push(list[k]);
    }
    return out.slice(0, -1);
  }
  return half(ps, 0, ps.length, 1).concat(half(ps, ps.length - 1, -1, -1));
}
function circle3(c, r, z) {
  var out = [];
  for (var k = 0; k < 48; k++) {
    var a = 2 * Math.PI * k / 48;
    out.push(project([c[0] + r * Math.cos(a), (c.length > 1 ? c[1] : 0) + r * Math.sin(a), z]));
  }
  return out;
}
function drawObstacles(seg) {
  seg.src.obstacles.forEach(function (o) {
    var c = o.center, r = o.radius;
    ctx.lineWidth = 1.2;
    ctx.strokeStyle = "rgba(60,60,60,0.75)";
    ctx.fillStyle = "rgba(110,110,110,0.28)";
    if (D === 3 && o.kind === "cylinder") {  // vertical, of infinite height: drawn over the scene's z range
      var bot = circle3(c, r, ZLO - 0.1 * RAD), top = circle3(c, r, ZHI + 0.1 * RAD);
      poly(hull(bot.concat(top)), true);
      ctx.fill();
      ctx.stroke();
      ctx.strokeStyle = "rgba(60,60,60,0.45)";
      poly(bot, true);
      ctx.stroke();
      poly(top, true);
      ctx.stroke();
    } else if (D === 3) {
      var q = project(vec3(c)), rr = r * q[3];
      var g = ctx.createRadialGradient(q[0] - rr / 3, q[1] - rr / 3, rr / 10, q[0], q[1], rr);
      g.addColorStop(0, "rgba(200,200,200,0.55)");
      g.addColorStop(1, "rgba(90,90,90,0.45)");
      ctx.fillStyle = g;
      ctx.beginPath();
      ctx.arc(q[0], q[1], rr, 0, 2 * Math.PI);
      ctx.fill();
      ctx.stroke();
    } else {  // a disc in the plane
      poly(circle3(c, r, 0), true);
      ctx.fill();
      ctx.stroke();
    }
  });
}
var EDGES = [[0, 1], [2, 3], [4, 5], [6, 7], [0, 2], [1, 3], [4, 6], [5, 7], [0, 4], [1, 5], [2, 6], [3, 7]];
function drawRegions(seg) {
  seg.src.regions.forEach(function (r) {
    var a = vec3(r.lower), b = vec3(r.upper), col = colour(r.vehicle);
    ctx.strokeStyle = col;
    ctx.lineWidth = 1.5;
    ctx.setLineDash([6, 4]);
    if (D === 1) {
      ctx.lineWidth = 5;
      ctx.globalAlpha = 0.35;
      ctx.setLineDash([]);
      line(project([a[0], 0, 0]), project([b[0], 0, 0]));
    } else if (D === 2) {
      poly([[a[0], a[1], 0], [b[0], a[1], 0], [b[0], b[1], 0], [a[0], b[1], 0]].map(project), true);
      ctx.globalAlpha = 0.07;
      ctx.fillStyle = col;
      ctx.fill();
      ctx.globalAlpha = 1;
      ctx.stroke();
    } else {
      var cs = [];
      for (var k = 0; k < 8; k++) cs.push(project([k & 1 ? b[0] : a[0], k & 2 ? b[1] : a[1], k & 4 ? b[2] : a[2]]));
      EDGES.forEach(function (e) { line(cs[e[0]], cs[e[1]]); });
    }
    ctx.globalAlpha = 1;
    ctx.setLineDash([]);
  });
}
function drawSafety(seg, q, i) {  // the ellipsoid of semi-axes eps/2 * ellipsoid, projected
  var e = seg.src.eps, ell = seg.src.ellipsoid, ax = [0, 0, 0], A = 0, B = 0, C = 0, d;
  if (!e) return;
  for (d = 0; d < D; d++) ax[d] = e / 2 * (ell ? ell[d] : 1);
  for (d = 0; d < 3; d++) {
    var a2 = ax[d] * ax[d];
    A += a2 * R.u[d] * R.u[d];
    B += a2 * R.u[d] * R.v[d];
    C += a2 * R.v[d] * R.v[d];
  }
  var m = (A + C) / 2, dd = Math.sqrt((A - C) * (A - C) / 4 + B * B), th = 0.5 * Math.atan2(2 * B, A - C);
  var rx = Math.sqrt(Math.max(m + dd, 0)) * q[3], ry = Math.sqrt(Math.max(m - dd, 0)) * q[3];
  ctx.beginPath();
  ctx.ellipse(q[0], q[1], Math.max(rx, 0.5), Math.max(ry, D === 1 ? 7 : 0.5), -th, 0, 2 * Math.PI);  // 1-D: a bar
  ctx.fillStyle = ctx.strokeStyle = colour(i);
  ctx.globalAlpha = 0.12;
  ctx.fill();
  ctx.globalAlpha = 0.55;
  ctx.lineWidth = 1;
  ctx.stroke();
  ctx.globalAlpha = 1;
}
function opt(id) { return $(id).checked; }
// many vehicles: projected into typed arrays, drawn as squares in one path a colour
var QX = new Float64Array(N), QY = new Float64Array(N), QS = new Float64Array(N), BUCKETS = [];
if (MANY) {
  for (var b0 = 0; b0 < HUES; b0++) BUCKETS.push([]);
  for (var i0 = 0; i0 < N; i0++) BUCKETS[i0 % HUES].push(i0);
  BUCKETS = BUCKETS.map(function (l) { return Int32Array.from(l); });
}
function projectAll(pos) {
  var persp = view.persp, dc = 3.2 * RAD, u = R.u, v = R.v, w = R.w;
  for (var i = 0; i < N; i++) {
    var x = pos[i * D] - CEN[0], y = (D > 1 ? pos[i * D + 1] : 0) - CEN[1], z = (D > 2 ? pos[i * D + 2] : 0) - CEN[2];
    var a = u[0] * x + u[1] * y, b = v[0] * x + v[1] * y + v[2] * z, s = SC;
    if (persp) s = SC * dc / Math.max(dc - (w[0] * x + w[1] * y + w[2] * z), 0.2 * RAD);
    QX[i] = CX + a * s;
    QY[i] = CY - b * s;
    QS[i] = s;
  }
}
// Thousands of dots are written into the canvas's pixels (one putImageData, which also clears
// the frame): a path of 10,000 squares takes the software rasteriser several times as long.
var IMG = null, IMG32 = null, RGBA = [];
function rgba(b) {  // the bucket's colour as a little-endian 0xAABBGGRR pixel
  var h = ((b * 137.508) % 360) / 360, sat = 0.65, l = 0.45, q = l < 0.5 ? l * (1 + sat) : l + sat - l * sat, p = 2 * l - q;
  function ch(t) {
    t = t < 0 ? t + 1 : t > 1 ? t - 1 : t;
    return t < 1 / 6 ? p + (q - p) * 6 * t : t < 1 / 2 ? q : t < 2 / 3 ? p + (q - p) * (2 / 3 - t) * 6 : p;
  }
  return ((255 << 24) | (Math.round(ch(h - 1 / 3) * 255) << 16) | (Math.round(ch(h) * 255) << 8) |
    Math.round(ch(h + 1 / 3) * 255)) >>> 0;
}
for (var b1 = 0; b1 < HUES; b1++) RGBA.push(rgba(b1));
function drawDots(r) {  // squares of side 2 r (CSS pixels) at QX, QY; replaces the whole frame
  var cw = canvas.width, chh = canvas.height, dpr = cw / Math.max(W, 1), side = Math.max(2, Math.round(2 * r * dpr));
  if (!IMG || IMG.width !== cw || IMG.height !== chh) {
    IMG = ctx.createImageData(cw, chh);
    IMG32 = new Uint32Array(IMG.data.buffer);
  }
  IMG32.fill(0);
  for (var b = 0; b < BUCKETS.length; b++) {
    var list = BUCKETS[b], col = RGBA[b];
    for (var k = 0; k < list.length; k++) {
      var x0 = Math.round(QX[list[k]] * dpr - side / 2), y0 = Math.round(QY[list[k]] * dpr - side / 2);
      if (x0 < 0 || y0 < 0 || x0 + side > cw || y0 + side > chh) continue;
      for (var y = y0; y < y0 + side; y++) IMG32.fill(col, y * cw + x0, y * cw + x0 + side);
    }
  }
  ctx.putImageData(IMG, 0, 0);
}

// ---- the frame: exact positions at the current time, then everything drawn from them
var clipIdx = 0, time = 0, playing = false, speed = 1, frames = 0;
var cur = {t: 0, segment: 0, localT: 0, pos: new Float64Array(N * D), close: null};
function compute() {
  var clip = clips[clipIdx], k = locate(clip, time), seg = clip.segs[k];
  var tl = Math.min(Math.max(time - seg.t0, 0), seg.T);
  cur.t = time;
  cur.segment = k;
  cur.localT = tl;
  evalSeg(seg, tl, cur.pos);
  cur.close = closest(cur.pos, seg.src.ellipsoid, FRAME_NB);
}
var projCache = {key: "", xy: null};
function projectedSamples(clip) {  // screen x, y of every sample, kept while the view does not change
  var key = [clipIdx, view.yaw, view.pitch, view.zoom, view.persp, W, H, CY].join(",");
  if (projCache.key !== key) {
    var xy = new Float64Array(clip.ts.length * N * 2);
    for (var k = 0; k < clip.ts.length; k++) {
      for (var i = 0; i < N; i++) {
        var a = project(pt(clip.pts[k], i));
        xy[(k * N + i) * 2] = a[0];
        xy[(k * N + i) * 2 + 1] = a[1];
      }
    }
    projCache = {key: key, xy: xy};
  }
  return projCache.xy;
}
function strokeSamples(xy, i, from, to, fresh) {
  if (fresh) ctx.beginPath();
  for (var k = from; k < to; k++) {
    var j = (k * N + i) * 2;
    if (k > from) ctx.lineTo(xy[j], xy[j + 1]);
    else ctx.moveTo(xy[j], xy[j + 1]);
  }
}
function render() {
  compute();
  setupView();
  frames++;
  var clip = clips[clipIdx], seg = clip.segs[cur.segment], i, xy = projectedSamples(clip), many = N > 50;
  var k0 = indexAt(clip, seg.t0), k1 = indexAt(clip, seg.t0 + seg.T), last = k0;
  while (last <= k1 && clip.ts[last] <= time) last++;
  if (MANY) {  // the dots first: writing the pixels clears the frame
    projectAll(cur.pos);
    drawDots(N > 2000 ? 1.5 : 2);
  } else {
    ctx.clearRect(0, 0, W, H);
  }
  drawGrid();
  if (opt("o-regions")) drawRegions(seg);
  if (opt("o-obstacles")) drawObstacles(seg);
  var qs = [];
  if (MANY) {
    qs = {length: N};  // the pair and its label need two points only
    if (cur.close) [cur.close.pair[0], cur.close.pair[1]].forEach(function (k) { qs[k] = project(pt(cur.pos, k)); });
  } else {
    for (i = 0; i < N; i++) qs.push(project(pt(cur.pos, i)));
  }
  if (D === 3 && N <= 200) {  // drop lines to the floor grid: a depth cue
    ctx.strokeStyle = "rgba(0,0,0,0.18)";
    ctx.lineWidth = 1;
    for (i = 0; i < N; i++) {
      var f = project([cur.pos[i * 3], cur.pos[i * 3 + 1], ZLO]);
      line(qs[i], f);
      ctx.fillStyle = "rgba(0,0,0,0.18)";
      ctx.fillRect(f[0] - 2, f[1] - 1, 4, 2);
    }
  }
  if (many && opt("o-paths")) {  // many vehicles: one grey stroke for all paths
    ctx.strokeStyle = "rgba(0,0,0,0.12)";
    ctx.lineWidth = 1;
    ctx.beginPath();
    for (i = 0; i < N; i++) strokeSamples(xy, i, k0, k1 + 1, false);
    ctx.stroke();
  }
  for (i = 0; i < N; i++) {  // paths and trails of the current edge, its start (circle) and goal (cross)
    if (many && !opt("o-trails")) break;
    ctx.strokeStyle = colour(i);
    if (!many && opt("o-paths")) {
      ctx.globalAlpha = 0.28;
      ctx.lineWidth = 1;
      ctx.setLineDash([3, 3]);
      strokeSamples(xy, i, k0, k1 + 1, true);
      ctx.stroke();
      ctx.setLineDash([]);
      ctx.globalAlpha = 1;
    }
    if (opt("o-trails") && last > k0) {  // many vehicles: the last fifth of the edge only
      ctx.lineWidth = many ? 1.2 : 2.2;
      strokeSamples(xy, i, many ? Math.max(k0, last - Math.ceil(S / 5)) : k0, last, true);
      if (MANY) ctx.lineTo(QX[i], QY[i]);
      else ctx.lineTo(qs[i][0], qs[i][1]);
      ctx.stroke();
    }
    if (many) continue;
    var s0 = project(pt(clip.pts[k0], i)), s1 = project(pt(clip.pts[k1], i));
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    ctx.arc(s0[0], s0[1], 4, 0, 2 * Math.PI);
    ctx.stroke();
    line([s1[0] - 4, s1[1] - 4], [s1[0] + 4, s1[1] + 4]);
    line([s1[0] - 4, s1[1] + 4], [s1[0] + 4, s1[1] - 4]);
  }
  var order = [];
  if (!MANY) {
    for (i = 0; i < N; i++) order.push(i);
    order.sort(function (a, b) { return qs[a][2] - qs[b][2]; });  // far first
  }
  if (opt("o-safety")) {
    if (MANY) for (i = 0; i < N; i++) drawSafety(seg, [QX[i], QY[i], 0, QS[i]], i);
    else order.forEach(function (i) { drawSafety(seg, qs[i], i); });
  }
  var cl = cur.close, eps = seg.src.eps, bad = cl && eps && cl.distance < eps * (1 - 1e-9), ink = bad ? "#d00" : "#111";
  if (cl) {
    var qa = qs[cl.pair[0]], qb = qs[cl.pair[1]];
    ctx.strokeStyle = ink;
    ctx.lineWidth = 2;
    ctx.setLineDash([7, 4]);
    line(qa, qb);
    ctx.setLineDash([]);
    [qa, qb].forEach(function (q) { ctx.beginPath(); ctx.arc(q[0], q[1], 10, 0, 2 * Math.PI); ctx.stroke(); });
  }
  var r = N > 200 ? 2.5 : 5.5;
  order.forEach(function (i) {
    var q = qs[i];
    ctx.beginPath();
    ctx.arc(q[0], q[1], r, 0, 2 * Math.PI);
    ctx.fillStyle = colour(i);
    ctx.fill();
    ctx.lineWidth = 1.5;
    ctx.strokeStyle = "#fff";
    ctx.stroke();
    if (N <= 30) {
      ctx.fillStyle = "#222";
      ctx.font = "bold 11px sans-serif";
      ctx.textAlign = "left";
      ctx.fillText(String(i), q[0] + 7, q[1] - 7);
    }
  });
  if (cl) {  // the distance, at the middle of the pair's line
    var pa = qs[cl.pair[0]], pb = qs[cl.pair[1]], mx = (pa[0] + pb[0]) / 2, my = (pa[1] + pb[1]) / 2;
    var txt = fmt(cl.distance, 2), tw;
    ctx.font = "bold 12px sans-serif";
    tw = ctx.measureText(txt).width;
    ctx.fillStyle = "rgba(255,255,255,0.9)";
    ctx.fillRect(mx - tw / 2 - 4, my - 9, tw + 8, 18);
    ctx.strokeStyle = ctx.fillStyle = ink;
    ctx.lineWidth = 1;
    ctx.strokeRect(mx - tw / 2 - 4, my - 9, tw + 8, 18);
    ctx.textAlign = "center";
    ctx.fillText(txt, mx, my + 4);
  }
  drawTriad();
  drawChart();
  readouts();
}
function drawChart() {
  var c = $("chart").getContext("2d"), w = 300, h = 110, clip = clips[clipIdx], data = chartOf(clip);
  var eps = 0, L = 34, RM = 6, TM = 14, BM = 18, ymax, scaled = false;
  c.clearRect(0, 0, w, h);
  clip.segs.forEach(function (s) { eps = Math.max(eps, s.src.eps || 0); scaled = scaled || !!s.src.ellipsoid; });
  ymax = eps * 1.2;
  data.d.forEach(function (v) { if (isFinite(v)) ymax = Math.max(ymax, v); });
  ymax = (ymax > 0 ? ymax : 1) * 1.05;
  function X(t) { return L + (w - L - RM) * t / clip.T; }
  function Y(v) { return h - BM - (h - BM - TM) * v / ymax; }
  c.fillStyle = "#444";
  c.font = "10px sans-serif";
  c.textAlign = "left";
  c.fillText(scaled ? "closest pair: \u2016\u0394/e\u2016" : "closest pair distance (m)", L, 10);
  c.strokeStyle = "#bbb";
  c.lineWidth = 1;
  c.strokeRect(L, TM, w - L - RM, h - BM - TM);
  c.textAlign = "right";
  c.fillText(num(ymax.toPrecision(2)), L - 3, TM + 8);
  c.fillText("0", L - 3, h - BM);
  c.textAlign = "center";
  c.fillText("0", L, h - 5);
  c.fillText(num(clip.T) + " s", w - RM - 12, h - 5);
  if (eps) {
    c.strokeStyle = c.fillStyle = "#d00";
    c.setLineDash([4, 3]);
    c.beginPath();
    c.moveTo(L, Y(eps));
    c.lineTo(w - RM, Y(eps));
    c.stroke();
    c.setLineDash([]);
    c.textAlign = "right";
    c.fillText("eps", L - 3, Y(eps) + 3);
  }
  c.strokeStyle = "#1f4e9c";
  c.lineWidth = 1.5;
  c.beginPath();
  data.t.forEach(function (t, k) {
    if (k) c.lineTo(X(t), Y(data.d[k]));
    else c.moveTo(X(t), Y(data.d[k]));
  });
  c.stroke();
  c.strokeStyle = c.fillStyle = "#111";
  c.lineWidth = 1;
  c.beginPath();
  c.moveTo(X(time), TM);
  c.lineTo(X(time), h - BM);
  c.stroke();
  if (cur.close) {
    c.beginPath();
    c.arc(X(time), Y(cur.close.distance), 3, 0, 2 * Math.PI);
    c.fill();
  }
}
function readouts() {
  var clip = clips[clipIdx], src = clip.segs[cur.segment].src, cl = cur.close, c = src.certificate;
  var rt = $("rtime"), el = $("rpair"), b = document.createElement("b"), txt;
  $("tval").textContent = "t = " + fmt(time, 2) + " / " + num(clip.T) + " s";
  rt.textContent = "";
  b.textContent = "t = " + fmt(time, 3) + " s";
  rt.appendChild(b);
  if (clip.segs.length > 1) {
    rt.appendChild(document.createTextNode("  (" + src.label + ", t = " + fmt(cur.localT, 2) + " s)"));
  }
  txt = N + " vehicle" + (N === 1 ? "" : "s") + ", " + D + "-D, T = " + num(clip.T) + " s";
  if (src.eps) txt += ", eps = " + num(src.eps) + " m";
  if (src.ellipsoid) txt += ", ellipsoid (" + src.ellipsoid.map(num).join(", ") + ")";
  txt += "; grid " + num(GRID) + " m" + (D === 3 ? " at z = " + num(ZLO) : "");
  $("meta").textContent = txt;
  txt = "";
  if (c && c.min_separation !== null) {
    txt = "certified minimum " + fmt(c.min_separation, 3) + (src.ellipsoid ? "" : " m");
    if (c.pair) txt += ", vehicles " + c.pair[0] + "\u2013" + c.pair[1];
    if (c.time !== null) txt += " at t = " + fmt(c.time, 2) + " s";
    if (clip.segs.length > 1) txt += " (this edge)";
  }
  $("cert").textContent = txt;
  if (!cl) {
    el.textContent = "closest pair: \u2014 (one vehicle)";
    el.className = "";
    return;
  }
  txt = "closest pair " + cl.pair[0] + "\u2013" + cl.pair[1] + ": ";
  txt += src.ellipsoid ? "\u2016\u0394/e\u2016 = " + fmt(cl.distance, 3) : fmt(cl.distance, 3) + " m";
  if (src.eps) txt += "  (eps " + num(src.eps) + ")";
  el.textContent = txt;
  el.className = src.eps && cl.distance < src.eps * (1 - 1e-9) ? "warn" : "";
}
function legend() {
  var lg = $("legend"), hasReg = false, hasObs = false;
  function row(swatch, text) {
    var d = document.createElement("div");
    d.appendChild(swatch);
    d.appendChild(document.createTextNode(text));
    lg.appendChild(d);
  }
  function sw(css, cls) {
    var s = document.createElement("span");
    s.className = cls || "sw";
    s.style.cssText = css;
    return s;
  }
  lg.textContent = "";
  if (N <= 16) for (var i = 0; i < N; i++) row(sw("background:" + colour(i), "dot"), "vehicle " + i);
  else row(sw("background:linear-gradient(90deg," + [0, 1, 2, 3, 4, 5].map(colour).join(",") + ")"), N + " vehicles");
  row(sw("border-top:2px dashed #111;height:0"), "closest pair & distance");
  row(sw("border-top:2px solid #555;height:0"), "trail (so far)");
  row(sw("border-top:1px dashed #999;height:0"), "certified path");
  if (D === 3 && N <= 200) {
    row(sw("border-left:1px solid #aaa;height:12px;width:1px;margin:0 20px 0 3px"), "drop line to the grid");
  }
  row(sw("border:1px solid #888;border-radius:50%;background:rgba(31,119,180,.15);width:12px;height:12px;" +
    "margin-right:10px"), "safety zone (eps/2)");
  if (N <= 50) row(sw("height:0"), "\u25cb start   \u00d7 goal");
  clips.forEach(function (c) {
    c.segs.forEach(function (s) {
      hasReg = hasReg || s.src.regions.length > 0;
      hasObs = hasObs || s.src.obstacles.length > 0;
    });
  });
  if (hasReg) row(sw("border:1.5px dashed #555;height:10px"), "region (vehicle's colour)");
  if (hasObs) row(sw("background:rgba(110,110,110,.35);border:1px solid #555"), "obstacle");
}

// ---- controls
var slider = $("time"), playBtn = $("play"), clipSel = $("clip"), lastTick = null, drag = null;
function setTime(t, fromSlider) {
  time = Math.min(Math.max(+t, 0), clips[clipIdx].T);
  if (!isFinite(time)) time = 0;
  if (!fromSlider) slider.value = String(time);
  render();
}
function setPlaying(p) {
  playing = p;
  playBtn.innerHTML = p ? "&#10074;&#10074; Pause" : "&#9654; Play";
  if (p) {
    if (time >= clips[clipIdx].T) setTime(0);
    lastTick = null;
    requestAnimationFrame(tick);
  }
}
function tick(now) {
  if (!playing) return;
  if (lastTick !== null) {
    var t = time + Math.min((now - lastTick) / 1000, 0.25) * speed;
    if (t >= clips[clipIdx].T) { t = clips[clipIdx].T; setPlaying(false); }
    setTime(t);
  }
  lastTick = now;
  if (playing) requestAnimationFrame(tick);
}
function selectClip(k) {
  var T = clips[k].T, sp = $("speed"), best = 0, goal = T / 12;
  var speeds = [0.1, 0.25, 0.5, 1, 2, 5, 10, 20, 50, 100, 200, 500, 1000];
  clipIdx = k;
  setPlaying(false);
  slider.max = String(T);
  sp.textContent = "";
  speeds.forEach(function (v, j) {  // a default that plays the clip in about 12 s
    var o = document.createElement("option");
    o.value = String(v);
    o.textContent = v + "\u00d7";
    sp.appendChild(o);
    if (Math.abs(Math.log(v / goal)) < Math.abs(Math.log(speeds[best] / goal))) best = j;
  });
  sp.selectedIndex = best;
  speed = +sp.value;
  setTime(0);
}
function zoomBy(f) { view.zoom = Math.min(Math.max(view.zoom * f, 0.05), 200); render(); }
slider.addEventListener("input", function () { setTime(parseFloat(slider.value), true); });
slider.addEventListener("change", function () { setTime(parseFloat(slider.value), true); });
playBtn.addEventListener("click", function () { setPlaying(!playing); });
$("speed").addEventListener("change", function () { speed = +$("speed").value; });
clips.forEach(function (c, k) {
  var o = document.createElement("option");
  o.value = String(k);
  o.textContent = c.label;
  clipSel.appendChild(o);
});
if (clips.length > 1) clipSel.classList.remove("hidden");
clipSel.addEventListener("change", function () { selectClip(+clipSel.value); });
$("zoomin").addEventListener("click", function () { zoomBy(1.25); });
$("zoomout").addEventListener("click", function () { zoomBy(0.8); });
$("reset").addEventListener("click", function () {
  view.yaw = DEF.yaw;
  view.pitch = DEF.pitch;
  view.zoom = 1;
  render();
});
["o-trails", "o-paths", "o-safety", "o-regions", "o-obstacles"].forEach(function (id) {
  $(id).addEventListener("change", render);
});
$("o-persp").addEventListener("change", function () { view.persp = $("o-persp").checked; render(); });
canvas.addEventListener("wheel", function (ev) {
  ev.preventDefault();
  zoomBy(Math.exp(-ev.deltaY * 0.0015));
}, {passive: false});
canvas.addEventListener("pointerdown", function (ev) {
  drag = [ev.clientX, ev.clientY];
  canvas.classList.add("drag");
  try { canvas.setPointerCapture(ev.pointerId); } catch (e) { /* a synthetic pointer */ }
});
canvas.addEventListener("pointermove", function (ev) {
  if (!drag) return;
  view.yaw -= (ev.clientX - drag[0]) * 0.01;
  view.pitch = Math.min(Math.max(view.pitch + (ev.clientY - drag[1]) * 0.01, -Math.PI / 2), Math.PI / 2);
  drag = [ev.clientX, ev.clientY];
  render();
});
function endDrag() { drag = null; canvas.classList.remove("drag"); }
canvas.addEventListener("pointerup", endDrag);
canvas.addEventListener("pointercancel", endDrag);
window.addEventListener("keydown", function (ev) {
  var tag = ev.target && ev.target.tagName;
  if (tag === "SELECT" || tag === "INPUT" && ev.key !== " ") return;
  if (ev.key === " ") { ev.preventDefault(); setPlaying(!playing); }
  else if (ev.key === "+" || ev.key === "=") zoomBy(1.25);
  else if (ev.key === "-") zoomBy(0.8);
});
window.addEventListener("resize", function () { resize(); render(); });

// ---- the read-only hook for tests and scripts: a copy of the frame drawn last
function snapshot() {
  var pos = [];
  for (var i = 0; i < N; i++) {
    var row = [];
    for (var d = 0; d < D; d++) row.push(cur.pos[i * D + d]);
    pos.push(row);
  }
  return {t: cur.t, T: clips[clipIdx].T, clip: clipIdx, label: clips[clipIdx].label, segment: cur.segment,
    localT: cur.localT, positions: pos, pair: cur.close ? cur.close.pair.slice() : null,
    distance: cur.close ? cur.close.distance : null, playing: playing, zoom: view.zoom, yaw: view.yaw,
    pitch: view.pitch, frames: frames};
}
window.frpqpViewer = Object.freeze({state: snapshot});
resize();
legend();
selectClip(0);
})();

// The mwmr run player: reads the `mwmr-data` element written by `mwmr_dmpc::sim::animation` and
// draws the run in a canvas. No network, no library. `window.mwmrPlayer` is its API.
(function () {
  "use strict";

  const D = JSON.parse(document.getElementById("mwmr-data").textContent);

  function bytes(b64) {
    const s = atob(b64);
    const u = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) u[i] = s.charCodeAt(i);
    return u;
  }
  // The arrays are little-endian, the byte order of every browser's platform.
  function floats(b64) {
    const u = bytes(b64);
    return new Float32Array(u.buffer, 0, u.length >> 2);
  }
  function doubles(b64) {
    const u = bytes(b64);
    return new Float64Array(u.buffer, 0, u.length >> 3);
  }

  const M = D.robots;
  const F = D.frames;
  const T = D.times;
  const poses = floats(D.poses); // [F][M][3]
  const slots = floats(D.slots); // [F][M][2]
  const flags = bytes(D.flags); // [F][M]
  const stats = doubles(D.stats); // [F][6]
  const STATS = 6;
  const duration = D.duration;
  const frameDt = F > 1 ? (T[F - 1] - T[0]) / (F - 1) : 1;
  const [halfL, halfW] = D.body;

  const canvas = document.getElementById("mwmr-canvas");
  const ctx = canvas.getContext("2d");
  const el = (id) => document.getElementById(id);
  const playBtn = el("mwmr-play");
  const slider = el("mwmr-slider");
  const clock = el("mwmr-clock");
  const statsBox = el("mwmr-stats");
  el("mwmr-title").textContent =
    D.name + " \u00b7 " + D.controller + " \u00b7 seed " + D.seed + " \u00b7 " + M +
    (M === 1 ? " robot" : " robots") + " \u00b7 " + D.obstacles.length + " obstacle(s)";
  slider.max = String(duration);

  // Robot colours: golden-angle hues, as RGB so that the page can say what it drew.
  function hslToRgb(h, s, l) {
    const k = (n) => (n + h / 30) % 12;
    const a = s * Math.min(l, 1 - l);
    const f = (n) => l - a * Math.max(-1, Math.min(k(n) - 3, Math.min(9 - k(n), 1)));
    return [Math.round(255 * f(0)), Math.round(255 * f(8)), Math.round(255 * f(4))];
  }
  const colours = [];
  for (let i = 0; i < M; i++) colours.push(hslToRgb((i * 137.508) % 360, 0.65, 0.45));
  const css = (c, a) => (a === undefined ? "rgb(" + c.join(",") + ")" : "rgba(" + c.join(",") + "," + a + ")");

  const show = {
    trail: M <= 20 ? Infinity : M <= 200 ? 10 : 3,
    slots: true,
    links: false,
    rings: true,
    ids: M <= 60,
  };
  el("mwmr-trail").value = String(show.trail);
  el("mwmr-ids").checked = show.ids;

  let t = 0;
  let playing = false;
  let speed = 1;
  let lastWall = null;
  let W = 0;
  let H = 0;
  let dpr = 1;
  const view = { scale: 1, cx: 0, cy: 0, fitted: true };
  // Where the last draw put each robot (CSS pixels from the canvas's top-left corner).
  const drawnX = new Float64Array(M);
  const drawnY = new Float64Array(M);
  const curX = new Float64Array(M);
  const curY = new Float64Array(M);
  const curTh = new Float64Array(M);

  const wrap = (a) => a - 2 * Math.PI * Math.floor((a + Math.PI) / (2 * Math.PI));

  // The frame at or before time `s`, and the fraction towards the next one.
  function locate(s) {
    if (s <= T[0] || F === 1) return [0, 0];
    if (s >= T[F - 1]) return [F - 1, 0];
    let lo = 0;
    let hi = F - 1;
    while (hi - lo > 1) {
      const mid = (lo + hi) >> 1;
      if (T[mid] <= s) lo = mid;
      else hi = mid;
    }
    return [lo, (s - T[lo]) / (T[lo + 1] - T[lo])];
  }

  function interpolate() {
    const [f, a] = locate(t);
    const g = a > 0 ? f + 1 : f;
    for (let i = 0; i < M; i++) {
      const p = (f * M + i) * 3;
      const q = (g * M + i) * 3;
      curX[i] = poses[p] + a * (poses[q] - poses[p]);
      curY[i] = poses[p + 1] + a * (poses[q + 1] - poses[p + 1]);
      curTh[i] = poses[p + 2] + a * wrap(poses[q + 2] - poses[p + 2]);
    }
    return [f, a, g];
  }

  function resize() {
    dpr = window.devicePixelRatio || 1;
    const w = Math.max(200, canvas.clientWidth);
    const reserved = 150;
    const h = Math.max(260, Math.min(Math.round(w * 0.7), window.innerHeight - reserved));
    if (w !== W || h !== H) {
      W = w;
      H = h;
      canvas.style.height = h + "px";
      canvas.width = Math.round(w * dpr);
      canvas.height = Math.round(h * dpr);
      if (view.fitted) fit();
    }
  }

  function fit() {
    const [x0, x1, y0, y1] = D.bounds;
    const sx = W / Math.max(x1 - x0, 1e-6);
    const sy = H / Math.max(y1 - y0, 1e-6);
    view.scale = 0.94 * Math.min(sx, sy);
    view.cx = 0.5 * (x0 + x1);
    view.cy = 0.5 * (y0 + y1);
    view.fitted = true;
  }

  const sx = (x) => W / 2 + (x - view.cx) * view.scale;
  const sy = (y) => H / 2 - (y - view.cy) * view.scale;
  function worldTransform() {
    ctx.setTransform(dpr * view.scale, 0, 0, -dpr * view.scale, dpr * sx(0), dpr * sy(0));
  }
  function screenTransform() {
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  }

  function niceStep(target) {
    const p = Math.pow(10, Math.floor(Math.log10(target)));
    for (const m of [1, 2, 5, 10]) if (m * p >= target) return m * p;
    return 10 * p;
  }

  function drawGrid() {
    const step = niceStep(60 / view.scale);
    const xa = view.cx - W / 2 / view.scale;
    const xb = view.cx + W / 2 / view.scale;
    const ya = view.cy - H / 2 / view.scale;
    const yb = view.cy + H / 2 / view.scale;
    screenTransform();
    ctx.strokeStyle = "#e6e6e6";
    ctx.lineWidth = 1;
    ctx.fillStyle = "#999";
    ctx.font = "10px system-ui, sans-serif";
    ctx.beginPath();
    for (let x = Math.ceil(xa / step) * step; x <= xb; x += step) {
      const X = Math.round(sx(x)) + 0.5;
      ctx.moveTo(X, 0);
      ctx.lineTo(X, H);
    }
    for (let y = Math.ceil(ya / step) * step; y <= yb; y += step) {
      const Y = Math.round(sy(y)) + 0.5;
      ctx.moveTo(0, Y);
      ctx.lineTo(W, Y);
    }
    ctx.stroke();
    const label = (v) => String(+v.toFixed(6));
    for (let x = Math.ceil(xa / step) * step; x <= xb; x += step) ctx.fillText(label(x), sx(x) + 2, H - 3);
    for (let y = Math.ceil(ya / step) * step; y <= yb; y += step) ctx.fillText(label(y), 2, sy(y) - 2);
    ctx.fillText("m", W - 12, 12);
  }

  function drawReference() {
    const r = D.reference;
    if (r.length < 4) return;
    worldTransform();
    ctx.strokeStyle = "#8a8a8a";
    ctx.lineWidth = 1.5 / view.scale;
    ctx.setLineDash([6 / view.scale, 4 / view.scale]);
    ctx.beginPath();
    ctx.moveTo(r[0], r[1]);
    for (let k = 2; k < r.length; k += 2) ctx.lineTo(r[k], r[k + 1]);
    ctx.stroke();
    ctx.setLineDash([]);
  }

  function roundedRectPath(hx, hy, m) {
    ctx.moveTo(-hx, -hy - m);
    ctx.lineTo(hx, -hy - m);
    ctx.arc(hx, -hy, m, -Math.PI / 2, 0);
    ctx.lineTo(hx + m, hy);
    ctx.arc(hx, hy, m, 0, Math.PI / 2);
    ctx.lineTo(-hx, hy + m);
    ctx.arc(-hx, hy, m, Math.PI / 2, Math.PI);
    ctx.lineTo(-hx - m, -hy);
    ctx.arc(-hx, -hy, m, Math.PI, 1.5 * Math.PI);
    ctx.closePath();
  }

  function drawObstacles() {
    worldTransform();
    for (const o of D.obstacles) {
      ctx.save();
      ctx.translate(o.center[0], o.center[1]);
      if (o.shape === "rectangle") ctx.rotate(o.angle || 0);
      ctx.fillStyle = "#a9adb3";
      ctx.strokeStyle = "#5f6368";
      ctx.lineWidth = 1.2 / view.scale;
      ctx.beginPath();
      if (o.shape === "circle") ctx.arc(0, 0, o.radius, 0, 2 * Math.PI);
      else ctx.rect(-o.length / 2, -o.width / 2, o.length, o.width);
      ctx.fill();
      ctx.stroke();
      if (D.r_obs > 0) {
        ctx.setLineDash([4 / view.scale, 4 / view.scale]);
        ctx.strokeStyle = "#8d9196";
        ctx.beginPath();
        if (o.shape === "circle") ctx.arc(0, 0, o.radius + D.r_obs, 0, 2 * Math.PI);
        else roundedRectPath(o.length / 2, o.width / 2, D.r_obs);
        ctx.stroke();
        ctx.setLineDash([]);
      }
      ctx.restore();
    }
  }

  function drawTrails(f) {
    if (!(show.trail > 0)) return;
    const back = show.trail === Infinity ? F : Math.max(1, Math.round(show.trail / frameDt));
    const first = Math.max(0, f - back);
    worldTransform();
    ctx.lineWidth = (M > 200 ? 0.8 : 1.4) / view.scale;
    for (let i = 0; i < M; i++) {
      ctx.strokeStyle = css(colours[i], 0.55);
      ctx.beginPath();
      let p = (first * M + i) * 3;
      ctx.moveTo(poses[p], poses[p + 1]);
      for (let k = first + 1; k <= f; k++) {
        p = (k * M + i) * 3;
        ctx.lineTo(poses[p], poses[p + 1]);
      }
      ctx.lineTo(curX[i], curY[i]);
      ctx.stroke();
    }
  }

  function slotAt(f, a, g, i) {
    const p = (f * M + i) * 2;
    const q = (g * M + i) * 2;
    return [slots[p] + a * (slots[q] - slots[p]), slots[p + 1] + a * (slots[q + 1] - slots[p + 1])];
  }

  function drawSlots(f, a, g) {
    if (!show.slots) return;
    worldTransform();
    const s = Math.max(halfL, 4 / view.scale);
    ctx.lineWidth = 1.2 / view.scale;
    for (let i = 0; i < M; i++) {
      const [x, y] = slotAt(f, a, g, i);
      ctx.strokeStyle = css(colours[i], 0.8);
      ctx.beginPath();
      ctx.moveTo(x - s, y);
      ctx.lineTo(x + s, y);
      ctx.moveTo(x, y - s);
      ctx.lineTo(x, y + s);
      ctx.stroke();
    }
  }

  function drawLinks() {
    if (!show.links || !(D.r_det > 0)) return;
    const r = D.r_det;
    const r2 = r * r;
    const cells = new Map();
    const key = (cx, cy) => cx * 73856093 + cy * 19349663;
    for (let i = 0; i < M; i++) {
      const k = key(Math.floor(curX[i] / r), Math.floor(curY[i] / r));
      const list = cells.get(k);
      if (list) list.push(i);
      else cells.set(k, [i]);
    }
    worldTransform();
    ctx.strokeStyle = "rgba(40,110,200,0.35)";
    ctx.lineWidth = 1 / view.scale;
    ctx.beginPath();
    for (let i = 0; i < M; i++) {
      const cx = Math.floor(curX[i] / r);
      const cy = Math.floor(curY[i] / r);
      for (let dx = -1; dx <= 1; dx++) {
        for (let dy = -1; dy <= 1; dy++) {
          const list = cells.get(key(cx + dx, cy + dy));
          if (!list) continue;
          for (const j of list) {
            if (j <= i) continue;
            const ex = curX[j] - curX[i];
            const ey = curY[j] - curY[i];
            if (ex * ex + ey * ey <= r2) {
              ctx.moveTo(curX[i], curY[i]);
              ctx.lineTo(curX[j], curY[j]);
            }
          }
        }
      }
    }
    ctx.stroke();
  }

  function drawRings(g) {
    if (!show.rings || !(D.r_coll > 0)) return;
    const r = D.r_coll / 2;
    worldTransform();
    ctx.lineWidth = 1 / view.scale;
    ctx.strokeStyle = "rgba(90,90,90,0.45)";
    ctx.beginPath();
    for (let i = 0; i < M; i++) {
      if (flags[g * M + i]) continue;
      ctx.moveTo(curX[i] + r, curY[i]);
      ctx.arc(curX[i], curY[i], r, 0, 2 * Math.PI);
    }
    ctx.stroke();
    ctx.lineWidth = 2.2 / view.scale;
    ctx.strokeStyle = "#e01010";
    ctx.fillStyle = "rgba(224,16,16,0.12)";
    ctx.beginPath();
    for (let i = 0; i < M; i++) {
      if (!flags[g * M + i]) continue;
      ctx.moveTo(curX[i] + r, curY[i]);
      ctx.arc(curX[i], curY[i], r, 0, 2 * Math.PI);
    }
    ctx.fill();
    ctx.stroke();
  }

  function drawRobots() {
    worldTransform();
    const min = 1.5 / view.scale; // at least 3 px across
    const a = Math.max(halfL, min);
    const b = Math.max(halfW, min);
    for (let i = 0; i < M; i++) {
      ctx.save();
      ctx.translate(curX[i], curY[i]);
      ctx.rotate(curTh[i]);
      ctx.fillStyle = css(colours[i]);
      ctx.fillRect(-a, -b, 2 * a, 2 * b);
      const leader = i === D.leader;
      if (view.scale * a > 2.5 || leader) {
        ctx.lineWidth = (leader ? 2.5 : 1) / view.scale;
        ctx.strokeStyle = leader ? "#000" : "#333";
        ctx.strokeRect(-a, -b, 2 * a, 2 * b);
      }
      if (view.scale * a > 4) {
        // The heading: a wedge in the front half, which leaves the centre in the body's colour.
        ctx.fillStyle = "#fff";
        ctx.beginPath();
        ctx.moveTo(0.9 * a, 0);
        ctx.lineTo(0.25 * a, 0.5 * b);
        ctx.lineTo(0.25 * a, -0.5 * b);
        ctx.closePath();
        ctx.fill();
      }
      ctx.restore();
      drawnX[i] = sx(curX[i]);
      drawnY[i] = sy(curY[i]);
    }
    if (show.ids) {
      screenTransform();
      ctx.font = "11px system-ui, sans-serif";
      ctx.fillStyle = "#111";
      const off = Math.hypot(a, b) * view.scale + 2;
      for (let i = 0; i < M; i++) ctx.fillText(String(D.ids[i]), drawnX[i] + off * 0.7, drawnY[i] - off * 0.7);
    }
  }

  const fmt = (v, d) => (Number.isFinite(v) ? v.toFixed(d) : "\u2014");

  function currentStats() {
    const [f] = locate(t);
    const s = f * STATS;
    return {
      time: t,
      frame: f,
      rms: { x: stats[s], y: stats[s + 1], theta: stats[s + 2] },
      minDistance: Number.isNaN(stats[s + 3]) ? null : stats[s + 3],
      minDistanceSoFar: Number.isNaN(stats[s + 4]) ? null : stats[s + 4],
      violations: stats[s + 5],
    };
  }

  function drawText() {
    const s = currentStats();
    clock.textContent = "t = " + t.toFixed(2) + " / " + duration.toFixed(2) + " s";
    statsBox.textContent =
      "RMS so far (52): x " + fmt(s.rms.x, 4) + " m   y " + fmt(s.rms.y, 4) + " m   \u03b8 " + fmt(s.rms.theta, 4) +
      " rad   |   min distance: now " + fmt(s.minDistance, 3) + " m, so far " + fmt(s.minDistanceSoFar, 3) +
      " m (R_coll " + D.r_coll + " m)   |   violations so far " + s.violations;
    slider.value = String(t);
    playBtn.innerHTML = playing ? "&#10073;&#10073;" : "&#9654;";
  }

  function draw() {
    resize();
    screenTransform();
    ctx.clearRect(0, 0, W, H);
    const [f, a, g] = interpolate();
    drawGrid();
    drawReference();
    drawObstacles();
    drawTrails(f);
    drawSlots(f, a, g);
    drawLinks();
    drawRings(g);
    drawRobots();
    drawText();
  }

  function seek(s) {
    const v = Number(s);
    t = Number.isFinite(v) ? Math.min(Math.max(v, 0), duration) : 0;
    draw();
    return t;
  }

  function setPlaying(on) {
    playing = on && F > 1;
    if (playing && t >= duration) t = 0;
    lastWall = null;
    draw();
  }

  function tick(now) {
    if (playing) {
      if (lastWall !== null) {
        t += ((now - lastWall) / 1000) * speed;
        if (t >= duration) {
          t = duration;
          playing = false;
        }
      }
      lastWall = now;
      draw();
    }
    window.requestAnimationFrame(tick);
  }

  function stepFrames(n) {
    const [f, a] = locate(t);
    const base = n < 0 && a > 0 ? f + 1 : f;
    seek(T[Math.min(Math.max(base + n, 0), F - 1)]);
  }

  // Controls.
  playBtn.addEventListener("click", () => setPlaying(!playing));
  slider.addEventListener("input", () => {
    playing = false;
    seek(slider.value);
  });
  el("mwmr-speed").addEventListener("change", (e) => {
    speed = Number(e.target.value) || 1;
  });
  el("mwmr-trail").addEventListener("change", (e) => {
    show.trail = Number(e.target.value);
    draw();
  });
  for (const name of ["slots", "links", "rings", "ids"]) {
    el("mwmr-" + name).addEventListener("change", (e) => {
      show[name] = e.target.checked;
      draw();
    });
  }
  el("mwmr-fit").addEventListener("click", () => {
    fit();
    draw();
  });
  // Controls give the focus back after use, so that space and the arrows reach the player
  // instead of pressing a button again or moving the slider twice.
  for (const c of document.querySelectorAll("#mwmr-player button, #mwmr-player input")) {
    c.addEventListener("change", () => c.blur());
    c.addEventListener("click", () => {
      if (c.tagName === "BUTTON") c.blur();
    });
  }
  document.addEventListener("keydown", (e) => {
    if (e.target && e.target.tagName === "SELECT") return;
    if (e.key === " ") {
      e.preventDefault();
      setPlaying(!playing);
    } else if (e.key === "ArrowRight" || e.key === "ArrowLeft") {
      e.preventDefault();
      playing = false;
      const dir = e.key === "ArrowRight" ? 1 : -1;
      if (e.shiftKey) seek(t + dir);
      else stepFrames(dir);
    } else if (e.key === "Home") {
      seek(0);
    } else if (e.key === "End") {
      seek(duration);
    } else if (e.key === "f") {
      fit();
      draw();
    }
  });
  canvas.addEventListener(
    "wheel",
    (e) => {
      e.preventDefault();
      const r = canvas.getBoundingClientRect();
      const mx = e.clientX - r.left;
      const my = e.clientY - r.top;
      const wx = view.cx + (mx - W / 2) / view.scale;
      const wy = view.cy - (my - H / 2) / view.scale;
      view.scale *= Math.exp(-e.deltaY * 0.0015);
      view.cx = wx - (mx - W / 2) / view.scale;
      view.cy = wy + (my - H / 2) / view.scale;
      view.fitted = false;
      draw();
    },
    { passive: false }
  );
  let drag = null;
  canvas.addEventListener("mousedown", (e) => {
    drag = { x: e.clientX, y: e.clientY, cx: view.cx, cy: view.cy };
  });
  window.addEventListener("mousemove", (e) => {
    if (!drag) return;
    view.cx = drag.cx - (e.clientX - drag.x) / view.scale;
    view.cy = drag.cy + (e.clientY - drag.y) / view.scale;
    view.fitted = false;
    draw();
  });
  window.addEventListener("mouseup", () => {
    drag = null;
  });
  canvas.addEventListener("dblclick", () => {
    fit();
    draw();
  });
  window.addEventListener("resize", draw);

  window.mwmrPlayer = {
    /** Shows time `s` (clamped to the run) and returns the time shown. */
    seek: seek,
    play: () => setPlaying(true),
    pause: () => setPlaying(false),
    isPlaying: () => playing,
    setSpeed: (s) => {
      speed = Number(s) || 1;
    },
    time: () => t,
    duration: duration,
    robots: M,
    frames: F,
    frameTimes: () => T.slice(),
    frameSamples: () => D.samples.slice(),
    ids: () => D.ids.slice(),
    /** Robot `i` at the time shown: pose (m, rad), slot (m), whether its ring is red. */
    state: (i) => {
      const [f, a] = locate(t);
      const g = a > 0 ? f + 1 : f;
      return {
        x: curX[i],
        y: curY[i],
        theta: curTh[i],
        slot: slotAt(f, a, g, i),
        violation: flags[g * M + i] !== 0,
      };
    },
    /** Where the last draw put robot `i`'s centre, CSS px from the canvas's top-left corner. */
    robotScreenPosition: (i) => ({ x: drawnX[i], y: drawnY[i] }),
    worldToScreen: (x, y) => ({ x: sx(x), y: sy(y) }),
    /** The canvas pixel at CSS px (x, y), `[r, g, b, a]`. */
    pixel: (x, y) => Array.from(ctx.getImageData(Math.floor(x * dpr), Math.floor(y * dpr), 1, 1).data),
    robotColour: (i) => colours[i].slice(),
    canvasRect: () => {
      const r = canvas.getBoundingClientRect();
      return { left: r.left, top: r.top, width: r.width, height: r.height };
    },
    stats: currentStats,
    show: (name, on) => {
      if (name === "trail") {
        show.trail = Number(on);
        el("mwmr-trail").value = String(show.trail);
      } else if (name in show) {
        show[name] = Boolean(on);
        el("mwmr-" + name).checked = show[name];
      }
      draw();
    },
    fit: () => {
      fit();
      draw();
    },
  };

  seek(0);
  window.requestAnimationFrame(tick);
})();

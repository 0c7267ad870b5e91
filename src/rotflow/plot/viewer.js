// rotflow's viewer page: evaluates the flows in the page (see rotflow.plot.viewer for the data format).
// Every position is computed in float64 from float32 coefficients, relative to D.centre.
(function () {
  "use strict";
  const D = JSON.parse(document.getElementById("rotflow-data").textContent);
  const dim = D.dim, n = D.n, centre = D.centre, tiny = D.tiny;

  function decode(b) {
    const s = atob(b.data), u8 = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) u8[i] = s.charCodeAt(i);
    return b.dtype === "f4" ? new Float32Array(u8.buffer) : new Int32Array(u8.buffer);
  }
  const blobs = D.blobs.map(decode);

  // Rotation matrix (row-major, dim x dim) by angle a about the unit axis (3D) or in the plane (2D).
  function rotation(axis, a) {
    const c = Math.cos(a), s = Math.sin(a);
    if (dim === 2) return [c, -s, s, c];
    const [x, y, z] = axis, k = 2 * Math.sin(a / 2) ** 2;  // I + s K + 2 sin^2(a/2) K^2
    return [1 - k * (y * y + z * z), -s * z + k * x * y, s * y + k * x * z,
            s * z + k * x * y, 1 - k * (x * x + z * z), -s * x + k * y * z,
            -s * y + k * x * z, s * x + k * y * z, 1 - k * (x * x + y * y)];
  }

  // Each builder returns eval(t, out): out (m * dim, float64) the positions at t, centred.
  const builders = {
    line(sp) {
      const x0 = blobs[sp.x0], x1 = blobs[sp.x1];
      return (t, out) => {
        if (t === 1) { out.set(x1); return out; }
        for (let i = 0; i < x0.length; i++) out[i] = x0[i] + t * (x1[i] - x0[i]);
        return out;
      };
    },
    helix(sp) {  // x_t = x0 + t u + A(t) w + B(t) v (rotflow._kernels.helix)
      const x0 = blobs[sp.x0], x1 = blobs[sp.x1], r = blobs[sp.r], m = x0.length / dim;
      const u = new Float64Array(dim === 3 ? 3 * m : 0), w = new Float64Array(dim * m), v = new Float64Array(dim * m);
      const q = new Float64Array(m), cq = new Float64Array(m), sq = new Float64Array(m), iq = new Float64Array(m);
      for (let i = 0; i < m; i++) {
        let angle;
        if (dim === 3) {
          const rx = r[3 * i], ry = r[3 * i + 1], rz = r[3 * i + 2];
          angle = Math.hypot(rx, ry, rz);
          let ax = 0, ay = 0, az = 1;
          if (angle > 0) { ax = rx / angle; ay = ry / angle; az = rz / angle; }
          const dx = x1[3 * i] - x0[3 * i], dy = x1[3 * i + 1] - x0[3 * i + 1], dz = x1[3 * i + 2] - x0[3 * i + 2];
          const h = dx * ax + dy * ay + dz * az;
          u[3 * i] = h * ax; u[3 * i + 1] = h * ay; u[3 * i + 2] = h * az;
          const wx = dx - h * ax, wy = dy - h * ay, wz = dz - h * az;
          w[3 * i] = wx; w[3 * i + 1] = wy; w[3 * i + 2] = wz;
          v[3 * i] = ay * wz - az * wy; v[3 * i + 1] = az * wx - ax * wz; v[3 * i + 2] = ax * wy - ay * wx;
        } else {
          angle = r[i];
          const dx = x1[2 * i] - x0[2 * i], dy = x1[2 * i + 1] - x0[2 * i + 1];
          w[2 * i] = dx; w[2 * i + 1] = dy; v[2 * i] = -dy; v[2 * i + 1] = dx;
        }
        let qq = 0.5 * angle;
        if (Math.abs(qq) < tiny) qq = tiny;
        q[i] = qq; cq[i] = Math.cos(qq); sq[i] = Math.sin(qq); iq[i] = 1 / sq[i];
      }
      return (t, out) => {
        if (t === 0) { out.set(x0); return out; }
        if (t === 1) { out.set(x1); return out; }
        for (let i = 0; i < m; i++) {
          const a = t * q[i], sa = Math.sin(a), ca = Math.cos(a), s = sa * iq[i];
          const cw = s * (ca * cq[i] + sa * sq[i]), cv = s * (sa * cq[i] - ca * sq[i]);
          for (let k = 0; k < dim; k++) {
            const j = dim * i + k;
            out[j] = x0[j] + cw * w[j] + cv * v[j] + (dim === 3 ? t * u[j] : 0);
          }
        }
        return out;
      };
    },
    aligned(sp) {  // the inner flow, turned, scaled and carried by the global motion (rotflow.align)
      const inner = build(sp.inner), c0 = sp.c0, c1 = sp.c1;
      return (t, out) => {
        inner(t, out);
        const R = rotation(sp.axis, t * sp.angle), s = Math.exp(t * sp.log_scale);
        const x = new Float64Array(dim);
        for (let i = 0; i < out.length; i += dim) {
          for (let k = 0; k < dim; k++) x[k] = out[i + k] - c0[k];
          for (let k = 0; k < dim; k++) {
            let acc = 0;
            for (let j = 0; j < dim; j++) acc += R[dim * k + j] * x[j];
            out[i + k] = s * acc + c0[k] + t * (c1[k] - c0[k]);
          }
        }
        return out;
      };
    },
    keys(sp) {  // piecewise through key shapes (rotflow.keyframes)
      const pieces = sp.pieces.map(build), T = sp.times;
      return (t, out) => {
        let k = 0;
        while (k + 1 < pieces.length && T[k + 1] <= t) k++;
        return pieces[k]((t - T[k]) / (T[k + 1] - T[k]), out);
      };
    },
    sampled(sp) {  // written steps, linearly interpolated between neighbours
      const X = blobs[sp.x], T = sp.times, size = X.length / T.length;
      return (t, out) => {
        let k = 0;
        while (k + 2 < T.length && T[k + 1] <= t) k++;
        const f = T.length === 1 ? 0 : Math.min(1, Math.max(0, (t - T[k]) / (T[k + 1] - T[k])));
        const a = k * size, b = Math.min(k + 1, T.length - 1) * size;
        if (f === 0) { for (let i = 0; i < size; i++) out[i] = X[a + i]; return out; }
        if (f === 1) { for (let i = 0; i < size; i++) out[i] = X[b + i]; return out; }
        for (let i = 0; i < size; i++) out[i] = X[a + i] + f * (X[b + i] - X[a + i]);
        return out;
      };
    },
    spokes(sp) {  // medial spokes in closed form (rotflow.medial.flow): tip = base + l(t) dir(t)
      return spokeBuilder(sp);
    },
  };

  function rotate(R, x, y, z) {
    return [R[0] * x + R[1] * y + R[2] * z, R[3] * x + R[4] * y + R[5] * z, R[6] * x + R[7] * y + R[8] * z];
  }
  function axisAngle(r, i) {
    const rx = r[3 * i], ry = r[3 * i + 1], rz = r[3 * i + 2], a = Math.hypot(rx, ry, rz);
    return a > 0 ? [[rx / a, ry / a, rz / a], a] : [[0, 0, 1], 0];
  }
  function spokeBuilder(sp) {
    const hub = build(sp.hub), hubs = new Float64Array(sp.n_hubs * 3);
    const idx = blobs[sp.atom], u0 = blobs[sp.u0], dr = blobs[sp.dir_r], l0 = blobs[sp.l0], l1 = blobs[sp.l1];
    const fr = sp.frame_r === null ? null : blobs[sp.frame_r], e0 = sp.e0 === null ? null : blobs[sp.e0];
    const off0 = sp.off0 === null ? null : blobs[sp.off0], off1 = sp.off1 === null ? null : blobs[sp.off1];
    const m = idx.length;
    return (t, out) => {  // out: m bases then m tips
      hub(t, hubs);
      for (let s = 0; s < m; s++) {
        const a = idx[s];
        const [bax, bang] = axisAngle(dr, s);
        let d = rotate(rotation(bax, t * bang), u0[3 * s], u0[3 * s + 1], u0[3 * s + 2]);
        let E = null;
        if (fr !== null) {  // the atom's frame at t: R(t angle) E0, columns; world = E (frame coordinates)
          const [fax, fang] = axisAngle(fr, a), R = rotation(fax, t * fang), e = e0.subarray(9 * a, 9 * a + 9);
          E = new Array(9);
          for (let r = 0; r < 3; r++) for (let c = 0; c < 3; c++)
            E[3 * r + c] = R[3 * r] * e[c] + R[3 * r + 1] * e[3 + c] + R[3 * r + 2] * e[6 + c];
          d = rotate(E, d[0], d[1], d[2]);
        }
        const len = Math.exp((1 - t) * Math.log(l0[s]) + t * Math.log(l1[s]));
        const base = [hubs[3 * a], hubs[3 * a + 1], hubs[3 * a + 2]];
        if (off0 !== null) {
          const o = [0, 1, 2].map((k) => (1 - t) * off0[3 * s + k] + t * off1[3 * s + k]);
          const ow = E === null ? o : rotate(E, o[0], o[1], o[2]);
          for (let k = 0; k < 3; k++) base[k] += ow[k];
        }
        for (let k = 0; k < 3; k++) {
          out[3 * s + k] = base[k];
          out[3 * (m + s) + k] = base[k] + len * d[k];
        }
      }
      return out;
    };
  }

  function build(sp) { return builders[sp.kind](sp); }

  const gd = document.getElementById("rotflow-plot");
  const panels = D.panels.map((p) => ({
    label: p.label, moving: p.moving, ghosts: p.ghosts, shape: build(p.shape), buf: new Float64Array(n * dim),
    spokes: p.spokes.map((s) => ({ trace: s.trace, m: s.m, at: build(s.flow), buf: new Float64Array(2 * s.m * 3) })),
  }));
  const faces = D.faces === null ? null : blobs[D.faces];

  function columns(buf, m, closed) {
    const extra = closed ? 1 : 0, cols = [];
    for (let k = 0; k < dim; k++) {
      const c = new Float64Array(m + extra);
      for (let i = 0; i < m; i++) c[i] = buf[dim * i + k] + centre[k];
      if (closed) c[m] = c[0];
      cols.push(c);
    }
    return cols;
  }
  function segments(buf, m) {  // base -> tip per spoke, separated by gaps
    const cols = [[], [], []];
    for (let s = 0; s < m; s++) for (let k = 0; k < 3; k++)
      cols[k].push(buf[3 * s + k] + centre[k], buf[3 * (m + s) + k] + centre[k], null);
    return cols;
  }
  function shapeAt(p, t) { return columns(p.shape(t, p.buf), n, D.closed); }

  // the traces: plotly's JSON from Python with the coordinates filled in here
  const traces = D.traces;
  for (const p of panels) {
    p.ghosts.forEach((g) => {
      const cols = shapeAt(p, g.t);
      Object.assign(traces[g.trace], { x: cols[0], y: cols[1] }, dim === 3 ? { z: cols[2] } : {});
    });
  }
  for (const i of D.mesh_traces) {
    const m = faces.length / 3, fi = new Int32Array(m), fj = new Int32Array(m), fk = new Int32Array(m);
    for (let f = 0; f < m; f++) { fi[f] = faces[3 * f]; fj[f] = faces[3 * f + 1]; fk[f] = faces[3 * f + 2]; }
    Object.assign(traces[i], { i: fi, j: fj, k: fk });
  }
  // per-vertex colours (plotly's mesh3d intensity, or marker colours): set once, never restyled, so both redraws
  // below keep them (restyle only sends x, y, z; the fast path writes positions and normals, not the colour buffer)
  for (const p of D.panels) {
    if (!p.colour) continue;
    const v = Array.from(blobs[p.colour.values]);
    if (D.closed) v.push(v[0]);  // a closed curve repeats its first vertex
    if (p.colour.where === "intensity") traces[p.moving].intensity = v;
    else traces[p.moving].marker.color = v;
  }

  const slider = document.getElementById("rotflow-t"), label = document.getElementById("rotflow-label");
  const button = document.getElementById("rotflow-play");
  const state = { t: D.t0, drawn: null, busy: false, playing: false, frames: 0, fast: false };

  // Large meshes: plotly's restyle rebuilds the whole gl-mesh3d from nested arrays (seconds for
  // 10^5 vertices), so their triangle positions and vertex normals are written into its WebGL
  // buffers directly (the layout it builds: per triangle the corners in reverse order, positions
  // scaled by the scene's dataScale); plotly's trace data are kept in step. Falls back on restyle.
  const uploaded = {};
  function fastMesh(trace, cols) {
    if (faces === null || n < D.fast_vertices) return false;
    const fd = gd._fullData[trace], lay = fd && gd._fullLayout[fd.scene], sc = lay && lay._scene;
    const obj = sc && sc.traces && sc.traces[fd.uid], mesh = obj && obj.mesh, m = faces.length / 3;
    if (!mesh || !mesh.trianglePositions || !mesh.triangleNormals || mesh.triangleCount !== m) return false;
    const s = sc.dataScale, P = new Float32Array(9 * m), nv = new Float64Array(3 * n), N = new Float32Array(9 * m);
    const X = cols[0], Y = cols[1], Z = cols[2];
    for (let f = 0; f < m; f++) {  // area-weighted vertex normals of the scaled positions
      const a = faces[3 * f], b = faces[3 * f + 1], c = faces[3 * f + 2];
      const ux = (X[b] - X[a]) * s[0], uy = (Y[b] - Y[a]) * s[1], uz = (Z[b] - Z[a]) * s[2];
      const vx = (X[c] - X[a]) * s[0], vy = (Y[c] - Y[a]) * s[1], vz = (Z[c] - Z[a]) * s[2];
      const nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
      for (const v of [a, b, c]) { nv[3 * v] += nx; nv[3 * v + 1] += ny; nv[3 * v + 2] += nz; }
    }
    for (let v = 0; v < n; v++) {
      const l = Math.hypot(nv[3 * v], nv[3 * v + 1], nv[3 * v + 2]) || 1;
      nv[3 * v] /= l; nv[3 * v + 1] /= l; nv[3 * v + 2] /= l;
    }
    for (let f = 0; f < m; f++) for (let c = 0; c < 3; c++) {
      const v = faces[3 * f + 2 - c], o = 9 * f + 3 * c;
      P[o] = X[v] * s[0]; P[o + 1] = Y[v] * s[1]; P[o + 2] = Z[v] * s[2];
      N[o] = nv[3 * v]; N[o + 1] = nv[3 * v + 1]; N[o + 2] = nv[3 * v + 2];
    }
    mesh.trianglePositions.update(P); mesh.triangleNormals.update(N);
    for (const target of [gd.data[trace], fd, obj.data]) if (target) { target.x = X; target.y = Y; target.z = Z; }
    uploaded[trace] = { positions: P, scale: Array.from(s) };
    sc.glplot.redraw();
    return true;
  }

  function draw() {  // draws state.t (the newest asked for), one restyle for every panel at once
    if (state.busy) return;
    state.busy = true;
    const t = state.t, upd = { x: [], y: [], z: [] }, idx = [];
    for (const p of panels) {
      const cols = shapeAt(p, t);
      if (dim === 3 && fastMesh(p.moving, cols)) { state.fast = true; continue; }
      upd.x.push(cols[0]); upd.y.push(cols[1]); if (dim === 3) upd.z.push(cols[2]);
      idx.push(p.moving);
      for (const s of p.spokes) {
        const c = segments(s.at(t, s.buf), s.m);
        upd.x.push(c[0]); upd.y.push(c[1]); upd.z.push(c[2]);
        idx.push(s.trace);
      }
    }
    if (dim === 2) delete upd.z;
    label.textContent = D.sd ? (t < 0 ? "-" : "+") + Math.abs(t).toFixed(2) + " SD" : "t = " + t.toFixed(3);
    Promise.resolve(idx.length ? Plotly.restyle(gd, upd, idx) : null).then(() => {
      state.busy = false; state.drawn = t; state.frames++;
      if (state.t !== t) draw();
    });
  }
  function setT(t) {
    state.t = Math.min(D.t1, Math.max(D.t0, Number(t)));
    slider.value = String(state.t);
    draw();
  }
  let last = null;
  function tick(now) {
    if (!state.playing) return;
    if (last !== null) {
      // real time, but at most 1/30 of the sweep per frame, so that a slow machine still shows it
      const t = state.t + Math.min((now - last) / 1000, D.seconds / 30) / D.seconds * (D.t1 - D.t0);
      if (t >= D.t1) { setT(D.t1); pause(); return; }
      setT(t);
    }
    last = now;
    requestAnimationFrame(tick);
  }
  function play() {
    if (state.playing) return;
    if (state.t >= D.t1) setT(D.t0);
    state.playing = true; last = null; button.textContent = "Pause";
    requestAnimationFrame(tick);
  }
  function pause() { state.playing = false; button.textContent = "Play"; }
  button.addEventListener("click", () => (state.playing ? pause() : play()));
  slider.addEventListener("input", () => { pause(); setT(parseFloat(slider.value)); });

  // moving traces start at t0 (filled before the first draw, so the page never shows empty panels)
  for (const p of panels) {
    const cols = shapeAt(p, D.t0);
    Object.assign(traces[p.moving], { x: cols[0], y: cols[1] }, dim === 3 ? { z: cols[2] } : {});
    for (const s of p.spokes) {
      const c = segments(s.at(D.t0, s.buf), s.m);
      Object.assign(traces[s.trace], { x: c[0], y: c[1], z: c[2] });
    }
  }
  window.rotflowViewer = {
    state, setT, play, pause, uploaded, t0: D.t0, t1: D.t1, panels: panels.map((p) => p.label),
    positions(i, t) { return Array.from(panels[i].shape(t, new Float64Array(n * dim)), (x, j) => x + centre[j % dim]); },
  };
  Plotly.newPlot(gd, traces, D.layout, D.config).then(() => { state.drawn = D.t0; gd.dataset.ready = "1"; });
})();

/* grainshape 3D grain viewer: dependency-free, WebGL with a canvas-2D fallback.
 *
 * Reads the meshes from <script type="application/json" id="grainshape-viewer-data">:
 *   {"grains": [{"label", "group", "color": [r,g,b], "vertices": [x,y,z,...], "faces": [i,j,k,...]}]}
 * Drag to rotate, wheel to zoom, double-click to reset, the selector picks the grain.
 * Add "?renderer=2d" (or "#renderer=2d") to the address to force the canvas-2D renderer.
 * Exposes window.grainshapeViewer = {renderer, grains, ready, select(i), litPixels(), snapshot(),
 * canvas} (used by the page check).
 */
(function () {
  "use strict";

  var BACKGROUND = [250, 250, 250];

  function parseData() {
    var node = document.getElementById("grainshape-viewer-data");
    if (!node) { return null; }
    return JSON.parse(node.textContent);
  }

  function wantCanvas2d() {
    var where = window.location.search + window.location.hash;
    return /renderer=2d/.test(where);
  }

  /* ---- small 3x3 matrix helpers (row-major arrays of 9) ---- */
  function matMul(a, b) {
    var out = new Array(9);
    for (var i = 0; i < 3; i++) {
      for (var j = 0; j < 3; j++) {
        out[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
      }
    }
    return out;
  }
  function rotX(t) { var c = Math.cos(t), s = Math.sin(t); return [1, 0, 0, 0, c, -s, 0, s, c]; }
  function rotY(t) { var c = Math.cos(t), s = Math.sin(t); return [c, 0, s, 0, 1, 0, -s, 0, c]; }
  function initialRotation() {
    /* z up, seen slightly from above, x to the right-front */
    return matMul(rotX(-1.15), [0.8, -0.6, 0, 0.6, 0.8, 0, 0, 0, 1]);
  }

  /* ---- per-grain geometry: centred, scaled to unit radius, flat normals ---- */
  function prepare(grain) {
    var v = grain.vertices, f = grain.faces, n = v.length / 3, i;
    var lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    for (i = 0; i < n; i++) {
      for (var k = 0; k < 3; k++) {
        lo[k] = Math.min(lo[k], v[3 * i + k]); hi[k] = Math.max(hi[k], v[3 * i + k]);
      }
    }
    var c = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2];
    var r = 0;
    for (i = 0; i < n; i++) {
      var dx = v[3 * i] - c[0], dy = v[3 * i + 1] - c[1], dz = v[3 * i + 2] - c[2];
      r = Math.max(r, Math.sqrt(dx * dx + dy * dy + dz * dz));
    }
    r = r || 1;
    var pts = new Float32Array(3 * n);
    for (i = 0; i < n; i++) {
      pts[3 * i] = (v[3 * i] - c[0]) / r;
      pts[3 * i + 1] = (v[3 * i + 1] - c[1]) / r;
      pts[3 * i + 2] = (v[3 * i + 2] - c[2]) / r;
    }
    var m = f.length / 3;
    var normals = new Float32Array(3 * m);
    for (i = 0; i < m; i++) {
      var a = 3 * f[3 * i], b = 3 * f[3 * i + 1], d = 3 * f[3 * i + 2];
      var ux = pts[b] - pts[a], uy = pts[b + 1] - pts[a + 1], uz = pts[b + 2] - pts[a + 2];
      var wx = pts[d] - pts[a], wy = pts[d + 1] - pts[a + 1], wz = pts[d + 2] - pts[a + 2];
      var nx = uy * wz - uz * wy, ny = uz * wx - ux * wz, nz = ux * wy - uy * wx;
      var len = Math.sqrt(nx * nx + ny * ny + nz * nz) || 1;
      normals[3 * i] = nx / len; normals[3 * i + 1] = ny / len; normals[3 * i + 2] = nz / len;
    }
    return {label: grain.label, group: grain.group, color: grain.color, points: pts,
            faces: f, normals: normals, nFaces: m, size: r, unit: grain.unit || "",
            extent: [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]]};
  }

  var LIGHT = (function () { var l = [-0.45, 0.6, 0.75], s = Math.hypot(l[0], l[1], l[2]);
    return [l[0] / s, l[1] / s, l[2] / s]; })();
  var AMBIENT = 0.3;

  /* ---- WebGL renderer ---- */
  function WebGLRenderer(canvas) {
    var gl = canvas.getContext("webgl", {preserveDrawingBuffer: true, antialias: true}) ||
             canvas.getContext("experimental-webgl", {preserveDrawingBuffer: true});
    if (!gl) { throw new Error("no WebGL context"); }
    this.gl = gl; this.name = "webgl"; this.canvas = canvas;
    var vs = "attribute vec3 p; attribute vec3 n; uniform mat3 R; uniform float zoom;" +
             "uniform float aspect; varying vec3 vn; void main() { vec3 q = R * p;" +
             "vn = R * n; gl_Position = vec4(q.x * zoom / aspect, q.y * zoom, -q.z * 0.5, 1.0); }";
    var fs = "precision mediump float; varying vec3 vn; uniform vec3 color; uniform vec3 light;" +
             "uniform float ambient; void main() { float d = max(dot(normalize(vn), light), 0.0);" +
             "gl_FragColor = vec4(min(color * (ambient + (1.0 - ambient) * d) * 1.15, 1.0), 1.0); }";
    function compile(type, src) {
      var s = gl.createShader(type); gl.shaderSource(s, src); gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) { throw new Error(gl.getShaderInfoLog(s)); }
      return s;
    }
    var prog = gl.createProgram();
    gl.attachShader(prog, compile(gl.VERTEX_SHADER, vs));
    gl.attachShader(prog, compile(gl.FRAGMENT_SHADER, fs));
    gl.linkProgram(prog);
    if (!gl.getProgramParameter(prog, gl.LINK_STATUS)) { throw new Error(gl.getProgramInfoLog(prog)); }
    this.prog = prog;
    this.loc = {p: gl.getAttribLocation(prog, "p"), n: gl.getAttribLocation(prog, "n"),
                R: gl.getUniformLocation(prog, "R"), zoom: gl.getUniformLocation(prog, "zoom"),
                aspect: gl.getUniformLocation(prog, "aspect"),
                color: gl.getUniformLocation(prog, "color"),
                light: gl.getUniformLocation(prog, "light"),
                ambient: gl.getUniformLocation(prog, "ambient")};
    this.pbuf = gl.createBuffer(); this.nbuf = gl.createBuffer(); this.count = 0;
  }
  WebGLRenderer.prototype.load = function (g) {
    var gl = this.gl, m = g.nFaces, pos = new Float32Array(9 * m), nor = new Float32Array(9 * m);
    for (var i = 0; i < m; i++) {
      for (var c = 0; c < 3; c++) {
        var vi = g.faces[3 * i + c];
        for (var k = 0; k < 3; k++) {
          pos[9 * i + 3 * c + k] = g.points[3 * vi + k];
          nor[9 * i + 3 * c + k] = g.normals[3 * i + k];
        }
      }
    }
    gl.bindBuffer(gl.ARRAY_BUFFER, this.pbuf); gl.bufferData(gl.ARRAY_BUFFER, pos, gl.STATIC_DRAW);
    gl.bindBuffer(gl.ARRAY_BUFFER, this.nbuf); gl.bufferData(gl.ARRAY_BUFFER, nor, gl.STATIC_DRAW);
    this.count = 3 * m; this.color = g.color;
  };
  WebGLRenderer.prototype.draw = function (R, zoom) {
    var gl = this.gl, L = this.loc, w = this.canvas.width, h = this.canvas.height;
    gl.viewport(0, 0, w, h);
    gl.clearColor(BACKGROUND[0] / 255, BACKGROUND[1] / 255, BACKGROUND[2] / 255, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST); gl.enable(gl.CULL_FACE); gl.cullFace(gl.BACK);
    gl.useProgram(this.prog);
    /* WebGL matrices are column-major: pass the transpose of the row-major R */
    gl.uniformMatrix3fv(L.R, false, [R[0], R[3], R[6], R[1], R[4], R[7], R[2], R[5], R[8]]);
    gl.uniform1f(L.zoom, zoom); gl.uniform1f(L.aspect, w / h);
    gl.uniform3fv(L.color, this.color); gl.uniform3fv(L.light, LIGHT); gl.uniform1f(L.ambient, AMBIENT);
    gl.bindBuffer(gl.ARRAY_BUFFER, this.pbuf); gl.enableVertexAttribArray(L.p);
    gl.vertexAttribPointer(L.p, 3, gl.FLOAT, false, 0, 0);
    gl.bindBuffer(gl.ARRAY_BUFFER, this.nbuf); gl.enableVertexAttribArray(L.n);
    gl.vertexAttribPointer(L.n, 3, gl.FLOAT, false, 0, 0);
    gl.drawArrays(gl.TRIANGLES, 0, this.count);
  };
  WebGLRenderer.prototype.litPixels = function () {
    var gl = this.gl, w = this.canvas.width, h = this.canvas.height, px = new Uint8Array(4 * w * h);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
    return countLit(px);
  };

  /* ---- canvas 2D renderer: back-face culling + painter's algorithm ---- */
  function Canvas2DRenderer(canvas) {
    var ctx = canvas.getContext("2d");
    if (!ctx) { throw new Error("no 2D canvas context"); }
    this.ctx = ctx; this.name = "canvas2d"; this.canvas = canvas;
  }
  Canvas2DRenderer.prototype.load = function (g) { this.g = g; };
  Canvas2DRenderer.prototype.draw = function (R, zoom) {
    var ctx = this.ctx, g = this.g, w = this.canvas.width, h = this.canvas.height;
    var s = 0.5 * h * zoom, n = g.points.length / 3, q = new Float32Array(3 * n), i;
    ctx.fillStyle = "rgb(" + BACKGROUND.join(",") + ")"; ctx.fillRect(0, 0, w, h);
    for (i = 0; i < n; i++) {
      var x = g.points[3 * i], y = g.points[3 * i + 1], z = g.points[3 * i + 2];
      q[3 * i] = R[0] * x + R[1] * y + R[2] * z;
      q[3 * i + 1] = R[3] * x + R[4] * y + R[5] * z;
      q[3 * i + 2] = R[6] * x + R[7] * y + R[8] * z;
    }
    var order = [], depth = new Float32Array(g.nFaces), shade = new Float32Array(g.nFaces);
    for (i = 0; i < g.nFaces; i++) {
      var nx = g.normals[3 * i], ny = g.normals[3 * i + 1], nz = g.normals[3 * i + 2];
      var vz = R[6] * nx + R[7] * ny + R[8] * nz;
      if (vz <= 0) { continue; }                       /* faces turned away are hidden */
      var vx = R[0] * nx + R[1] * ny + R[2] * nz, vy = R[3] * nx + R[4] * ny + R[5] * nz;
      var a = g.faces[3 * i], b = g.faces[3 * i + 1], c = g.faces[3 * i + 2];
      depth[i] = q[3 * a + 2] + q[3 * b + 2] + q[3 * c + 2];
      shade[i] = AMBIENT + (1 - AMBIENT) * Math.max(0, vx * LIGHT[0] + vy * LIGHT[1] + vz * LIGHT[2]);
      order.push(i);
    }
    order.sort(function (p, r) { return depth[p] - depth[r]; });   /* far to near */
    var cx = w / 2, cy = h / 2;
    for (var j = 0; j < order.length; j++) {
      var f = order[j], ia = 3 * g.faces[3 * f], ib = 3 * g.faces[3 * f + 1], ic = 3 * g.faces[3 * f + 2];
      var k = Math.min(1, shade[f] * 1.15);
      var col = "rgb(" + Math.round(255 * Math.min(1, g.color[0] * k)) + "," +
                Math.round(255 * Math.min(1, g.color[1] * k)) + "," +
                Math.round(255 * Math.min(1, g.color[2] * k)) + ")";
      ctx.fillStyle = col; ctx.strokeStyle = col; ctx.lineWidth = 0.6;
      ctx.beginPath();
      ctx.moveTo(cx + s * q[ia], cy - s * q[ia + 1]);
      ctx.lineTo(cx + s * q[ib], cy - s * q[ib + 1]);
      ctx.lineTo(cx + s * q[ic], cy - s * q[ic + 1]);
      ctx.closePath(); ctx.fill(); ctx.stroke();
    }
  };
  Canvas2DRenderer.prototype.litPixels = function () {
    var w = this.canvas.width, h = this.canvas.height;
    return countLit(this.ctx.getImageData(0, 0, w, h).data);
  };

  function pixelHash(px) {
    var h = 0;
    for (var i = 0; i < px.length; i++) { h = (h + px[i] * ((i % 251) + 1)) % 2147483647; }
    return h;
  }
  WebGLRenderer.prototype.snapshot = function () {
    var gl = this.gl, w = this.canvas.width, h = this.canvas.height, px = new Uint8Array(4 * w * h);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
    return pixelHash(px);
  };
  Canvas2DRenderer.prototype.snapshot = function () {
    return pixelHash(this.ctx.getImageData(0, 0, this.canvas.width, this.canvas.height).data);
  };

  function countLit(px) {
    var lit = 0;
    for (var i = 0; i < px.length; i += 4) {
      if (Math.abs(px[i] - BACKGROUND[0]) + Math.abs(px[i + 1] - BACKGROUND[1]) +
          Math.abs(px[i + 2] - BACKGROUND[2]) > 24) { lit++; }
    }
    return lit;
  }

  /* ---- the viewer: state, events, selector ---- */
  function start() {
    var root = document.getElementById("grainshape-viewer");
    var data = parseData();
    if (!root || !data) { return; }
    var canvas = root.querySelector("canvas"), select = root.querySelector("select");
    var info = root.querySelector(".viewer-info");
    var grains = data.grains.map(prepare), renderer = null;
    if (!wantCanvas2d()) {
      try { renderer = new WebGLRenderer(canvas); } catch (e) { renderer = null; }
    }
    if (!renderer) {
      /* a canvas that gave a WebGL context cannot give a 2D one: use a fresh canvas */
      if (canvas.getContext("2d") === null) {
        var fresh = canvas.cloneNode(false); canvas.parentNode.replaceChild(fresh, canvas); canvas = fresh;
      }
      renderer = new Canvas2DRenderer(canvas);
    }
    var state = {R: initialRotation(), zoom: 0.85, index: 0};
    function redraw() { renderer.draw(state.R, state.zoom); }
    function choose(i) {
      state.index = i; renderer.load(grains[i]); redraw();
      var g = grains[i];
      var box = g.extent.map(function (x) { return x.toPrecision(3); }).join(" \u00d7 ");
      info.textContent = g.group + ": " + g.label + " \u2014 " + g.nFaces + " faces, " +
        (g.points.length / 3) + " vertices, box " + box + (g.unit ? " " + g.unit : "") +
        " (each grain fills the view), renderer " + renderer.name;
    }
    var groups = {};
    grains.forEach(function (g, i) {
      if (!groups[g.group]) {
        groups[g.group] = document.createElement("optgroup");
        groups[g.group].label = g.group; select.appendChild(groups[g.group]);
      }
      var opt = document.createElement("option"); opt.value = String(i); opt.textContent = g.label;
      groups[g.group].appendChild(opt);
    });
    select.addEventListener("change", function () { choose(parseInt(select.value, 10)); });
    var drag = null;
    canvas.addEventListener("pointerdown", function (e) {
      drag = [e.clientX, e.clientY];
      try { canvas.setPointerCapture(e.pointerId); } catch (err) { /* synthetic or finished pointer */ }
    });
    canvas.addEventListener("pointermove", function (e) {
      if (!drag) { return; }
      var dx = e.clientX - drag[0], dy = e.clientY - drag[1]; drag = [e.clientX, e.clientY];
      state.R = matMul(rotX(dy * 0.01), matMul(rotY(dx * 0.01), state.R)); redraw();
    });
    function stop() { drag = null; }
    canvas.addEventListener("pointerup", stop); canvas.addEventListener("pointercancel", stop);
    canvas.addEventListener("wheel", function (e) {
      e.preventDefault();
      state.zoom = Math.min(8, Math.max(0.2, state.zoom * Math.exp(-e.deltaY * 0.0015))); redraw();
    }, {passive: false});
    canvas.addEventListener("dblclick", function () {
      state.R = initialRotation(); state.zoom = 0.85; redraw();
    });
    if (grains.length) { choose(0); }
    window.grainshapeViewer = {
      renderer: renderer.name, grains: grains.length, ready: grains.length > 0,
      select: function (i) { select.value = String(i); choose(i); },
      litPixels: function () { return renderer.litPixels(); },
      snapshot: function () { return renderer.snapshot(); },
      canvas: canvas
    };
  }

  if (document.readyState === "loading") {
    document.addEventListener("DOMContentLoaded", start);
  } else {
    start();
  }
})();

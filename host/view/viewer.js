// coweld view: draws the scene of host/view/scene_model.hpp with three.js (r111, the global
// THREE of Debian's libjs-three). Hand-written; no other library.
//
// Kinematics: each robot is a chain of nested frames built as common/math/opw_kinematics.cpp
// link_frames() builds them (1 = Rz(t1); 2 = T(a1, b, c1) Ry(t2); 3 = T(0, 0, c2) Ry(t3);
// 4 = T(a2, 0, c3) Rz(t4); 5 = Ry(t5); 6 = T(0, 0, c4) Rz(t6); t_i = sign_i q_i - offset_i), then
// the flange and the tool. The capsules hang in their link frames, so setting six angles a robot
// poses every capsule as the collision check does. The page checks that on the scene's
// reference samples (exact joints, the C++ capsule endpoints) and reports the largest
// difference as fk_max_error_m in the status element (#coweld-status), with the robot and
// sample counts, the non-background pixels of the first frame and every error caught.
(function () {
  "use strict";
  var status = { ok: false, robots: 0, samples: 0, events: 0, errors: window.coweldErrors };
  function writeStatus() {
    status.ok = status.errors.length === 0 && status.ready === true;
    var el = document.getElementById("coweld-status");
    el.textContent = JSON.stringify(status);
    el.className = status.errors.length ? "failed" : "";
  }
  window.coweldWriteStatus = writeStatus;

  var scene = JSON.parse(document.getElementById("coweld-scene").textContent);
  var S = scene.samples;
  var count = S.count;
  var period = S.period;
  var BACKGROUND = 0x1d2229;

  // --- samples: integers as second differences -> Float64Array (scene_model.hpp) -------------
  function decode(d2, quantum) {
    var out = new Float64Array(d2.length), step = 0, n = 0;
    for (var i = 0; i < d2.length; ++i) { step += d2[i]; n += step; out[i] = n * quantum; }
    return out;
  }
  var Q = S.q.map(function (robot) { return robot.map(function (axis) { return decode(axis, S.joint_quantum); }); });
  var OP = S.object_p.map(function (a) { return decode(a, S.position_quantum); });
  var OQ = S.object_q.map(function (a) { return decode(a, S.quaternion_quantum); });
  status.robots = scene.robots.length;
  status.samples = Math.min.apply(null, [OP[0].length].concat(Q.map(function (r) {
    return Math.min.apply(null, r.map(function (a) { return a.length; }));
  })));
  status.events = scene.events.length;
  function timeOf(k) { return S.t0 + k * period; }
  function sampleAt(t) { return Math.max(0, Math.min(count - 1, Math.round((t - S.t0) / period))); }

  // --- three.js scene ---------------------------------------------------------------------
  var view = document.getElementById("view");
  var renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(1);
  renderer.setClearColor(BACKGROUND, 1);
  view.appendChild(renderer.domElement);
  var world = new THREE.Scene();
  var camera = new THREE.PerspectiveCamera(40, 1, 0.01, 100);
  camera.up.set(0, 0, 1);
  world.add(new THREE.HemisphereLight(0xeef4ff, 0x303030, 0.75));
  var sun = new THREE.DirectionalLight(0xffffff, 0.65);
  sun.position.set(2, -3, 5);
  world.add(sun);

  function setPose(obj, pose) {
    obj.position.set(pose.p[0], pose.p[1], pose.p[2]);
    obj.quaternion.set(pose.q[1], pose.q[2], pose.q[3], pose.q[0]);  // scene: w x y z
  }
  function v3(a) { return new THREE.Vector3(a[0], a[1], a[2]); }
  function material(color, opacity) {
    return new THREE.MeshLambertMaterial({ color: color, transparent: opacity < 1, opacity: opacity,
                                          depthWrite: opacity >= 1 });
  }
  var sphereGeometry = new THREE.SphereBufferGeometry(1, 20, 12);
  var cylinderGeometry = new THREE.CylinderBufferGeometry(1, 1, 1, 20, 1, true);
  // A capsule p0-p1 (local frame), radius r: a cylinder along the segment and two spheres.
  function capsule(p0, p1, r, mat) {
    var g = new THREE.Group(), a = v3(p0), b = v3(p1), d = b.clone().sub(a), len = d.length();
    [a, b].forEach(function (p) {
      var s = new THREE.Mesh(sphereGeometry, mat);
      s.position.copy(p); s.scale.set(r, r, r); g.add(s);
    });
    if (len > 1e-9) {
      var c = new THREE.Mesh(cylinderGeometry, mat);
      c.position.copy(a).add(b).multiplyScalar(0.5);
      c.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), d.clone().normalize());
      c.scale.set(r, len, r);
      g.add(c);
    }
    g.userData = { p0: a, p1: b, materials: [mat] };
    return g;
  }

  // Robots: base frame -> link 1..6 -> flange -> tcp.
  var ROBOT_COLORS = { transfer: [0xe08a2e, 0x5fb87a, 0xc9743f, 0x9bc45a], welding: [0x4f8fd8, 0x45b0c8] };
  var robots = scene.robots.map(function (r, i) {
    var root = new THREE.Group();
    setPose(root, r.base);
    var links = [root];
    for (var l = 1; l <= 6; ++l) { var f = new THREE.Group(); links[l - 1].add(f); links.push(f); }
    var o = r.opw;
    links[2].position.set(o.a1, o.b, o.c1);
    links[3].position.set(0, 0, o.c2);
    links[4].position.set(o.a2, 0, o.c3);
    links[6].position.set(0, 0, o.c4);
    var flange = new THREE.Group(); setPose(flange, r.flange); links[6].add(flange);
    var tcp = new THREE.Group(); setPose(tcp, r.tool); flange.add(tcp);
    var palette = ROBOT_COLORS[r.role] || ROBOT_COLORS.transfer;
    var color = palette[i % palette.length];
    var shapes = {};
    r.capsules.forEach(function (c) {
      var m = capsule(c.p0, c.p1, c.r, material(color, 1));
      links[c.link].add(m);
      shapes[c.label] = m;
    });
    var toolColor = r.role === "welding" ? 0xb87333 : 0x6b7480;
    var tool = capsule(r.tool_capsule.p0, r.tool_capsule.p1, r.tool_capsule.r, material(toolColor, 1));
    flange.add(tool);
    shapes[r.tool_capsule.label] = tool;
    // The base plate (drawn only; not part of the collision model).
    var plate = new THREE.Mesh(new THREE.CylinderBufferGeometry(0.16, 0.16, 0.02, 32), material(0x3b434d, 1));
    plate.rotation.x = Math.PI / 2; plate.position.z = -0.01;
    root.add(plate);
    var axes = new THREE.AxesHelper(0.12); tcp.add(axes);
    world.add(root);
    return { spec: r, root: root, links: links, shapes: shapes, tool: tool, color: color };
  });

  function setJoints(robot, q) {
    var o = robot.spec.opw, L = robot.links, t = [];
    for (var a = 0; a < 6; ++a) t.push(o.signs[a] * q[a] - o.offsets[a]);
    L[1].rotation.set(0, 0, t[0]);
    L[2].rotation.set(0, t[1], 0);
    L[3].rotation.set(0, t[2], 0);
    L[4].rotation.set(0, 0, t[3]);
    L[5].rotation.set(0, t[4], 0);
    L[6].rotation.set(0, 0, t[5]);
  }

  // Workpiece (object frame o) with its seam; pipes are the check's solids.
  var object = new THREE.Group();
  var pipes = {};
  scene.workpiece.pipes.forEach(function (p) {
    var g = new THREE.Group(); setPose(g, p.centre);
    var m = new THREE.Mesh(new THREE.CylinderBufferGeometry(p.radius, p.radius, p.length, 40, 1, false),
                           material(0xa9b4bf, 0.8));
    m.rotation.x = Math.PI / 2;  // three's cylinder runs along y; the solid's axis is z
    g.add(m);
    g.userData = { materials: [m.material] };
    object.add(g);
    pipes[p.label] = g;
  });
  var seamGeometry = new THREE.BufferGeometry().setFromPoints(scene.workpiece.seam.map(v3));
  object.add(new THREE.Line(seamGeometry, new THREE.LineBasicMaterial({ color: 0xff3030 })));
  world.add(object);

  // Obstacles, cell bounds, floor grid.
  scene.obstacles.forEach(function (o) {
    var g = new THREE.Group(); setPose(g, o.pose);
    var geom = o.shape === "box" ? new THREE.BoxBufferGeometry(o.size[0], o.size[1], o.size[2])
                                 : new THREE.CylinderBufferGeometry(o.radius, o.radius, o.length, 32);
    var m = new THREE.Mesh(geom, material(0x6f7c5a, 0.55));
    if (o.shape !== "box") m.rotation.x = Math.PI / 2;
    g.add(m);
    world.add(g);
  });
  (function () {
    var lo = v3(scene.bounds.min), hi = v3(scene.bounds.max), size = hi.clone().sub(lo);
    var box = new THREE.LineSegments(new THREE.EdgesGeometry(new THREE.BoxBufferGeometry(size.x, size.y, size.z)),
                                     new THREE.LineBasicMaterial({ color: 0x44505e }));
    box.position.copy(lo).add(hi).multiplyScalar(0.5);
    world.add(box);
    var grid = new THREE.GridHelper(4, 40, 0x3d4652, 0x2b323b);
    grid.rotation.x = Math.PI / 2;
    world.add(grid);
  })();

  // Torch path (world), the welded part brighter.
  var torchLines = scene.torch_path.map(function (tp) {
    var pos = new Float32Array(tp.points);
    var all = new THREE.BufferGeometry(); all.setAttribute("position", new THREE.BufferAttribute(pos, 3));
    var done = new THREE.BufferGeometry(); done.setAttribute("position", new THREE.BufferAttribute(pos, 3));
    world.add(new THREE.Line(all, new THREE.LineBasicMaterial({ color: 0x355c7d })));
    world.add(new THREE.Line(done, new THREE.LineBasicMaterial({ color: 0x9be7ff })));
    return { samples: tp.samples, done: done };
  });

  // Occupied map voxels (capped by the C++ side, the largest first).
  if (scene.map) {
    var n = scene.map.drawn, vox = scene.map.voxels;
    if (n > 0) {
      var inst = new THREE.InstancedMesh(new THREE.BoxBufferGeometry(1, 1, 1), material(0x8a6fb0, 0.35), n);
      var mtx = new THREE.Matrix4();
      for (var i = 0; i < n; ++i) {
        var s = vox[4 * i + 3];
        mtx.makeScale(s, s, s).setPosition(vox[4 * i], vox[4 * i + 1], vox[4 * i + 2]);
        inst.setMatrixAt(i, mtx);
      }
      world.add(inst);
    }
  }

  // Closest pairs of the check: a line between the nearest points, shown near their sample.
  var pairLine = new THREE.Line(new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(), new THREE.Vector3()]),
                                new THREE.LineBasicMaterial({ color: 0xffff00, depthTest: false }));
  pairLine.visible = false;
  pairLine.renderOrder = 10;  // drawn over everything: the nearest points are often inside a shape's neighbour
  world.add(pairLine);
  var pairDots = new THREE.Group(); world.add(pairDots);
  function shapeOf(label) {
    for (var i = 0; i < robots.length; ++i) if (robots[i].shapes[label]) return robots[i].shapes[label];
    return pipes[label] || null;
  }

  // --- state and drawing ------------------------------------------------------------------
  var current = 0;
  var highlighted = [];
  function highlight(label, color) {
    var s = shapeOf(label);
    if (!s) return;
    s.userData.materials.forEach(function (m) {
      if (!m.userData.base) m.userData.base = m.color.getHex();
      m.color.setHex(color);
      highlighted.push(m);
    });
  }
  function clearHighlights() {
    highlighted.forEach(function (m) { m.color.setHex(m.userData.base); });
    highlighted = [];
  }
  var check = scene.check;
  var pairWindow = check ? Math.max(check.every, Math.round(0.1 / period)) : 0;

  function poseAt(k, exact) {
    robots.forEach(function (r, i) {
      var q = exact ? exact.q[i] : Q[i].map(function (a) { return a[k]; });
      setJoints(r, q);
    });
    if (exact) setPose(object, exact.object);
    else {
      object.position.set(OP[0][k], OP[1][k], OP[2][k]);
      object.quaternion.set(OQ[1][k], OQ[2][k], OQ[3][k], OQ[0][k]).normalize();
    }
    world.updateMatrixWorld(true);
  }

  function showSample(k) {
    current = k;
    poseAt(k, null);
    clearHighlights();
    pairLine.visible = false;
    while (pairDots.children.length) pairDots.remove(pairDots.children[0]);
    var active = [];
    if (check) {
      check.spans.forEach(function (sp) {
        if (k >= sp.first_sample && k <= sp.last_sample) {
          highlight(sp.first, 0xff2020); highlight(sp.second, 0xff2020);
          active.push(sp);
        }
      });
      check.classes.forEach(function (c) {
        if (!c.found || Math.abs(k - c.sample) > pairWindow) return;
        highlight(c.clearance.first, 0xffff40); highlight(c.clearance.second, 0xffff40);
        if (c.clearance.points) {
          var a = pairLine.geometry.attributes.position, p0 = c.clearance.point_first, p1 = c.clearance.point_second;
          a.setXYZ(0, p0[0], p0[1], p0[2]); a.setXYZ(1, p1[0], p1[1], p1[2]); a.needsUpdate = true;
          pairLine.geometry.computeBoundingSphere();
          pairLine.visible = true;
          [c.clearance.point_first, c.clearance.point_second].forEach(function (p) {
            var d = new THREE.Mesh(sphereGeometry, new THREE.MeshBasicMaterial({ color: 0xffff00, depthTest: false }));
            d.position.copy(v3(p)); d.scale.set(0.012, 0.012, 0.012); d.renderOrder = 10; pairDots.add(d);
          });
        }
      });
    }
    torchLines.forEach(function (tl) {
      var n = 0;
      while (n < tl.samples.length && tl.samples[n] <= k) ++n;
      tl.done.setDrawRange(0, n);
    });
    updatePanel(k, active);
    drawTimeline();
    slider.value = String(k);
    render();
    status.sample = k;
    status.t = timeOf(k);
    if (status.ready) writeStatus();
  }

  function render() { renderer.render(world, camera); }

  // --- camera: drag to orbit, shift/right-drag to pan, wheel to zoom --------------------------
  var target = new THREE.Vector3(), orbit = { az: -0.9, el: 0.45, dist: 3 };
  function placeCamera() {
    var ce = Math.cos(orbit.el);
    camera.position.set(target.x + orbit.dist * ce * Math.cos(orbit.az), target.y + orbit.dist * ce * Math.sin(orbit.az),
                        target.z + orbit.dist * Math.sin(orbit.el));
    camera.lookAt(target);
  }
  function frameAll() {
    poseAt(0, null);
    var box = new THREE.Box3();
    robots.forEach(function (r) { box.expandByObject(r.root); });
    box.expandByObject(object);
    box.getCenter(target);
    var size = new THREE.Vector3(); box.getSize(size);
    orbit.dist = 0.8 * Math.max(size.x, size.y, size.z) / Math.tan(camera.fov * Math.PI / 360);
    placeCamera();
  }
  function frameWorkpiece() {
    object.getWorldPosition(target);
    orbit.dist = 0.7;
    placeCamera();
  }
  document.getElementById("frame-cell").addEventListener("click", function () { frameAll(); showSample(current); });
  document.getElementById("frame-work").addEventListener("click", function () { frameWorkpiece(); render(); });
  document.getElementById("toggle-panel").addEventListener("click", function () {
    var p = document.getElementById("panel");
    p.style.display = p.style.display === "none" ? "" : "none";
  });
  (function () {
    var drag = null;
    renderer.domElement.addEventListener("contextmenu", function (e) { e.preventDefault(); });
    renderer.domElement.addEventListener("mousedown", function (e) {
      drag = { x: e.clientX, y: e.clientY, pan: e.button === 2 || e.shiftKey };
    });
    window.addEventListener("mouseup", function () { drag = null; });
    window.addEventListener("mousemove", function (e) {
      if (!drag) return;
      var dx = e.clientX - drag.x, dy = e.clientY - drag.y;
      drag.x = e.clientX; drag.y = e.clientY;
      if (drag.pan) {
        var s = orbit.dist * 0.0015, right = new THREE.Vector3(), up = new THREE.Vector3();
        camera.matrixWorld.extractBasis(right, up, new THREE.Vector3());
        target.addScaledVector(right, -dx * s).addScaledVector(up, dy * s);
      } else {
        orbit.az -= dx * 0.006;
        orbit.el = Math.max(-1.5, Math.min(1.5, orbit.el + dy * 0.006));
      }
      placeCamera(); render();
    });
    renderer.domElement.addEventListener("wheel", function (e) {
      e.preventDefault();
      orbit.dist *= Math.exp(e.deltaY * 0.001);
      placeCamera(); render();
    }, { passive: false });
  })();

  // --- panel ------------------------------------------------------------------------------
  var panel = document.getElementById("panel");
  function esc(s) {
    return String(s).replace(/[&<>"]/g, function (c) { return { "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" }[c]; });
  }
  function fmt(v, d) { return v === null || v === undefined || !isFinite(v) ? "-" : v.toFixed(d); }
  function deg(v) { return fmt(v * 180 / Math.PI, 3); }
  var trace = scene.trace;
  function traceIndex(t) {
    if (!trace || trace.t.length === 0) return -1;
    var lo = 0, hi = trace.t.length - 1;
    while (hi - lo > 1) { var mid = (lo + hi) >> 1; if (trace.t[mid] <= t) lo = mid; else hi = mid; }
    return Math.abs(trace.t[hi] - t) < Math.abs(trace.t[lo] - t) ? hi : lo;
  }
  function phasesAt(k) {
    return scene.phases.filter(function (p) { return k >= p.first && k <= p.last; }).map(function (p) { return p.name; });
  }
  function updatePanel(k, activeSpans) {
    var t = timeOf(k), h = [];
    h.push("<h1>" + esc(scene.title || "coweld view") + "</h1>");
    h.push('<div class="note">cell ' + esc(scene.cell.name) + ", " + scene.job.robots + " robots, " + count +
           " samples of " + fmt(period * 1000, 1) + " ms (" + fmt(scene.job.duration, 2) + " s), " +
           scene.events.length + " events</div>");
    var ph = phasesAt(k), step = scene.steps.filter(function (s) { return k >= s.first && k <= s.last; });
    h.push("<h2>sample " + k + " &middot; t " + fmt(t, 3) + " s &middot; " + (step.length ? esc(step[0].name) + " &middot; " : "") +
           (ph.length ? esc(ph.join(", ")) : "free motion") + "</h2>");
    h.push("<table><tr><th>joints (deg, plan)</th><th>J1</th><th>J2</th><th>J3</th><th>J4</th><th>J5</th><th>J6</th></tr>");
    var ti = traceIndex(t);
    robots.forEach(function (r, i) {
      h.push("<tr><td>" + esc(r.spec.name) + "</td>" + Q[i].map(function (a) { return "<td>" + deg(a[k]) + "</td>"; }).join("") + "</tr>");
      if (ti >= 0 && trace.joints.length > i && trace.joints[i].length >= 6 * (ti + 1)) {
        var m = trace.joints[i].slice(6 * ti, 6 * ti + 6);
        h.push('<tr class="note"><td>&nbsp;measured</td>' + m.map(function (v) { return "<td>" + deg(v) + "</td>"; }).join("") + "</tr>");
      }
    });
    h.push("</table>");
    if (trace) {
      h.push("<h2>" + esc(trace.kind) + (ti >= 0 ? " at t " + fmt(trace.t[ti], 3) + " s" : "") + "</h2>");
      h.push('<div class="note">' + esc(trace.source) + "<br>" + esc(trace.note) + "</div><table><tr><th>internal force</th><th>|f| N</th><th>error N</th></tr>");
      trace.force_robots.forEach(function (name, a) {
        h.push("<tr><td>" + esc(name) + "</td><td>" + fmt(ti >= 0 ? trace.force[a][ti] : NaN, 3) + "</td><td>" +
               fmt(ti >= 0 ? trace.force_error[a][ti] : NaN, 3) + "</td></tr>");
      });
      h.push("</table>");
    }
    if (check) {
      h.push("<h2>collision check (every " + check.every + " of " + check.samples + " samples)</h2><table>");
      check.classes.forEach(function (c, i) {
        if (!c.found) { h.push("<tr><td>" + c["class"] + "</td><td colspan=3>no pair</td></tr>"); return; }
        var cl = c.clearance;
        h.push("<tr><td>" + c["class"] + '</td><td class="' + (cl.collision ? "bad" : "good") + '">' +
               (cl.collision ? "overlap " + fmt(cl.depth * 1000, 1) : fmt(cl.distance * 1000, 1)) + " mm</td><td>" +
               esc(cl.first) + " &ndash; " + esc(cl.second) + '</td><td><button data-sample="' + c.sample + '">t ' +
               fmt(c.t, 2) + "</button></td></tr>");
      });
      h.push("</table>");
      h.push(check.collision ? '<div class="bad">' + check.spans.length + " colliding spans (red on the timeline)" +
                               (activeSpans.length ? ", here: " + activeSpans.map(function (s) {
                                 return esc(s.first) + " &ndash; " + esc(s.second); }).join("; ") : "") + "</div>"
                             : '<div class="good">no collision at the checked samples</div>');
    } else {
      h.push('<div class="note">not checked (coweld view --no-check)</div>');
    }
    if (scene.map) {
      h.push('<div class="note">map ' + esc(scene.map.file) + ": " + scene.map.drawn + " of " + scene.map.occupied_leaves +
             " occupied leaves drawn" + (scene.map.drawn < scene.map.occupied_leaves ? " (capped at " + scene.map.cap +
             ", the largest first)" : "") + "</div>");
    }
    h.push('<div id="legend">' + robots.map(function (r) {
             return '<span><i style="background:#' + ("00000" + r.color.toString(16)).slice(-6) + '"></i>' + esc(r.spec.name) +
                    " (" + esc(r.spec.role) + ", " + esc(r.spec.model) + ")</span>"; }).join("") +
           '<span><i style="background:#b87333"></i>torch</span><span><i style="background:#6b7480"></i>gripper</span>' +
           '<span><i style="background:#ff3030"></i>seam</span><span><i style="background:#9be7ff"></i>torch path</span>' +
           '<span><i style="background:#ffff40"></i>closest pair</span><span><i style="background:#ff2020"></i>colliding</span></div>');
    panel.innerHTML = h.join("");
  }
  panel.addEventListener("click", function (e) {
    var s = e.target.getAttribute && e.target.getAttribute("data-sample");
    if (s !== null && s !== undefined) { stop(); showSample(Number(s)); }
  });

  // --- timeline ---------------------------------------------------------------------------
  var marks = document.getElementById("marks"), slider = document.getElementById("slider");
  slider.max = String(count - 1);
  var TIMELINE_LEFT = 90;  // px for the row labels
  var EVENT_STYLE = { grasp: ["#7bd88f", "grasp"], release: ["#c0c0c0", "release"], arc_on: ["#ffb347", "arc on"],
                      arc_off: ["#ff7f50", "arc off"], segment_start: ["#8888ff", ""], segment_end: ["#8888ff", ""] };
  function drawTimeline() {
    var w = marks.clientWidth || 800, h = 78;
    if (marks.width !== w) marks.width = w;
    marks.height = h;
    var g = marks.getContext("2d"), pad = 8, left = TIMELINE_LEFT;
    function x(k) { return left + (w - left - pad) * (count > 1 ? k / (count - 1) : 0); }
    g.fillStyle = "#151a20"; g.fillRect(0, 0, w, h);
    g.font = "10px sans-serif";
    scene.phases.forEach(function (p) {
      var row = p.name === "arc on" ? 14 : 4;
      g.fillStyle = p.name === "arc on" ? "#b86b1f" : "#2f6f45";
      g.fillRect(x(p.first), row, Math.max(1, x(p.last) - x(p.first)), 9);
    });
    g.fillStyle = "#9fb3c8";
    g.fillText("closed chain", pad, 12); g.fillText("arc on", pad, 22); g.fillText("events", pad, 40);
    scene.events.forEach(function (e, i) {
      var st = EVENT_STYLE[e.kind] || ["#ffffff", e.kind];
      g.strokeStyle = st[0]; g.beginPath(); g.moveTo(x(e.sample) + 0.5, 24); g.lineTo(x(e.sample) + 0.5, 46); g.stroke();
      if (st[1]) { g.fillStyle = st[0]; g.fillText(st[1], x(e.sample) + 2, 44 - 9 * (i % 2)); }
    });
    if (check) {
      check.spans.forEach(function (sp) {
        g.fillStyle = "#e02828";
        g.fillRect(x(sp.first_sample), 50, Math.max(1, x(sp.last_sample) - x(sp.first_sample)), 10);
      });
      check.classes.forEach(function (c) {
        if (!c.found) return;
        g.fillStyle = "#ffff40";
        g.beginPath(); g.moveTo(x(c.sample), 62); g.lineTo(x(c.sample) - 4, 70); g.lineTo(x(c.sample) + 4, 70); g.fill();
      });
      g.fillStyle = "#9fb3c8"; g.fillText("colliding", pad, 59); g.fillText("closest pairs", pad, 70);
    }
    g.strokeStyle = "#ffffff"; g.lineWidth = 2;
    g.beginPath(); g.moveTo(x(current), 0); g.lineTo(x(current), h); g.stroke();
    g.lineWidth = 1;
    document.getElementById("clock").textContent = "t " + fmt(timeOf(current), 3) + " s of " + fmt(timeOf(count - 1), 2) +
                                                   " s, sample " + current + " / " + (count - 1);
  }
  marks.addEventListener("click", function (e) {
    var r = marks.getBoundingClientRect(), f = (e.clientX - r.left - TIMELINE_LEFT) / (r.width - TIMELINE_LEFT - 8);
    stop(); showSample(Math.max(0, Math.min(count - 1, Math.round(f * (count - 1)))));
  });
  slider.addEventListener("input", function () { stop(); showSample(Number(slider.value)); });

  // --- playback at real speed -----------------------------------------------------------------
  var playing = false, last = 0, playTime = 0;
  var playButton = document.getElementById("play"), speed = document.getElementById("speed");
  function stop() { playing = false; playButton.textContent = "play"; }
  function tick(now) {
    if (!playing) return;
    playTime += (now - last) / 1000 * Number(speed.value);
    last = now;
    var k = sampleAt(playTime);
    if (k >= count - 1) { showSample(count - 1); stop(); return; }
    showSample(k);
    requestAnimationFrame(tick);
  }
  playButton.addEventListener("click", function () {
    if (playing) { stop(); return; }
    if (current >= count - 1) current = 0;
    playing = true; playButton.textContent = "pause";
    playTime = timeOf(current); last = performance.now();
    requestAnimationFrame(tick);
  });

  function resize() {
    var w = view.clientWidth || window.innerWidth, h = view.clientHeight || window.innerHeight;
    renderer.setSize(w, h);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
    drawTimeline();
    render();
  }
  window.addEventListener("resize", resize);

  // --- the URL hash picks the sample (#t=12.5 or #sample=2500) and the view (&view=workpiece) -
  function fromHash() {
    var m = /(?:^|[#&])t=([-+0-9.eE]+)/.exec(location.hash), n = /(?:^|[#&])sample=([0-9]+)/.exec(location.hash);
    if (m) return sampleAt(Number(m[1]));
    if (n) return Math.min(count - 1, Number(n[1]));
    return 0;
  }
  window.addEventListener("hashchange", function () { stop(); showSample(fromHash()); });

  // --- exactness: the page's chain at the reference samples against the C++ capsules ----------
  function fkError() {
    var worst = 0, p = new THREE.Vector3();
    scene.reference.forEach(function (ref) {
      poseAt(0, ref);
      ref.capsules.forEach(function (c) {
        var m = robots[c.robot].shapes[c.label];
        if (!m) throw new Error("reference capsule " + c.label + " has no shape on the page");
        [[m.userData.p0, c.p0], [m.userData.p1, c.p1]].forEach(function (pair) {
          p.copy(pair[0]).applyMatrix4(m.matrixWorld);
          worst = Math.max(worst, p.distanceTo(v3(pair[1])));
        });
      });
    });
    return worst;
  }

  // Pixels of the frame that are not the background (after the first render).
  function drawnPixels() {
    var gl = renderer.getContext(), w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
    var px = new Uint8Array(w * h * 4), n = 0;
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
    var br = (BACKGROUND >> 16) & 255, bg = (BACKGROUND >> 8) & 255, bb = BACKGROUND & 255;
    for (var i = 0; i < px.length; i += 4) {
      if (Math.abs(px[i] - br) + Math.abs(px[i + 1] - bg) + Math.abs(px[i + 2] - bb) > 24) ++n;
    }
    status.canvas = [w, h];
    return n;
  }

  status.fk_max_error_m = fkError();
  status.reference_samples = scene.reference.length;
  frameAll();
  resize();
  var k0 = fromHash();
  showSample(k0);
  if (/(?:^|[#&])view=workpiece/.test(location.hash)) { frameWorkpiece(); render(); }
  status.nonbackground_pixels = drawnPixels();
  status.check = check ? { spans: check.spans.length, classes: check.classes.filter(function (c) { return c.found; }).length } : null;
  status.voxels = scene.map ? scene.map.drawn : 0;
  status.trace_points = trace ? trace.t.length : 0;
  status.ready = true;
  writeStatus();
  // #...&play starts playing at once (status.sample follows the playback).
  if (/(?:^|[#&])play(?:&|$)/.test(location.hash)) playButton.click();
})();

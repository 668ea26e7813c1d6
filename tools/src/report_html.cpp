#include "report_html.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "json_text.hpp"
#include "output_folder.hpp"
#include "parameters.hpp"
#include "tracetwin/core/geometry.hpp"

#ifndef TRACETWIN_PLOTLY_JS
#define TRACETWIN_PLOTLY_JS ""
#endif
#ifndef TRACETWIN_VERSION
#define TRACETWIN_VERSION "?"
#endif

namespace tracetwin::tools {

namespace {
std::string series(const std::vector<double>& v) {
  std::string s;
  for (double d : v) {
    if (!s.empty()) s.push_back(',');
    s.append(short_number(d));
  }
  return "[" + s + "]";
}

std::string xyz_arrays(const core::Points& p, std::size_t max_points = 1u << 30) {
  const std::size_t step =
      std::max<std::size_t>(1, p.size() / max_points + (p.size() % max_points != 0));
  std::string x, y, z;
  for (std::size_t i = 0; i < p.size(); i += step) {
    char b[24];
    for (int a = 0; a < 3; ++a) {
      std::string& out = a == 0 ? x : a == 1 ? y : z;
      if (!out.empty()) out.push_back(',');
      std::snprintf(b, sizeof b, "%.2f", p[i][a] * 1e3);
      out.append(b);
    }
  }
  return "x:[" + x + "],y:[" + y + "],z:[" + z + "]";
}
std::string base64(const std::string& in) {
  static const char* t = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  std::size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(in[i]) << 16) |
                       (static_cast<unsigned char>(in[i + 1]) << 8) |
                       static_cast<unsigned char>(in[i + 2]);
    out += t[v >> 18], out += t[(v >> 12) & 63], out += t[(v >> 6) & 63], out += t[v & 63];
  }
  if (i < in.size()) {
    unsigned v = static_cast<unsigned char>(in[i]) << 16;
    if (i + 1 < in.size()) v |= static_cast<unsigned char>(in[i + 1]) << 8;
    out += t[v >> 18], out += t[(v >> 12) & 63];
    out += i + 1 < in.size() ? t[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}
// Text for an HTML page: the markup characters escaped.
std::string html_text(const std::string& t) {
  std::string o;
  for (char c : t) {
    if (c == '<')
      o += "&lt;";
    else if (c == '>')
      o += "&gt;";
    else if (c == '&')
      o += "&amp;";
    else if (c == '"')
      o += "&quot;";
    else if (c == '\'')
      o += "&#39;";
    else
      o += c;
  }
  return o;
}

}  // namespace

std::string report_html(const LoadedScenario& ls, const core::PipelineResult& r,
                        const Evaluation& ev, const sim::TaskCurve& truth, const TruthRecorder& rec,
                        const ReportContext& context,
                        const std::optional<TrainingScore>& training) {
  std::ostringstream h;
  h << "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>tracetwin: "
    << html_text(ls.scenario.name) << "</title><style>body{font-family:sans-serif;margin:1em}"
    << "table{border-collapse:collapse}td,th{border:1px solid #aaa;padding:2px 8px;"
    << "text-align:right}.plot{width:100%;height:600px}.params td{text-align:left}"
    << ".params tr.set{background:#ffd}"
    << "#verdict{font-size:1.4em;font-weight:bold;padding:.5em 1em;border-radius:4px;color:#fff}"
    << ".pass{background:#2a7d2a}.fail{background:#b22222}.stopped{background:#8a5a00}"
    << "td.ok{background:#dff3df}td.miss{background:#f8d4d4}.chart{width:100%;height:"
    << 40 + 22 * r.stages.size() << "px}figure{display:inline-block;margin:.5em}"
    << ".scale{height:10px;background:linear-gradient(to right,#800000,#f00,#ff0,#0ff,#00f,"
    << "#000080)}</style><script>" << file_bytes(TRACETWIN_PLOTLY_JS)
    << "</script></head><body><h1>" << html_text(ls.scenario.name) << "</h1><p>"
    << html_text(ls.scenario.description) << " — seed " << ls.scenario.seed
    << "</p><p id=\"run\">tracetwin " << TRACETWIN_VERSION << ", " << html_text(context.date)
    << " UTC: <code>" << html_text(context.command) << "</code></p>";
  // The verdict first, then each bound beside its figure.
  auto sig3 = [](double v) {
    std::ostringstream o;
    o.precision(3);
    o << v;
    return o.str();
  };
  const bool stopped = !r.failed_stage.empty();
  h << "<div id=\"verdict\" class=\""
    << (stopped   ? "stopped"
        : ev.pass ? "pass"
                  : "fail")
    << "\">"
    << (stopped   ? "STOPPED in stage '" + html_text(r.failed_stage) + "': " + html_text(r.error)
        : ev.pass ? std::string("WITHIN BOUNDS")
                  : "A BOUND MISSED (" + std::to_string(ev.misses.size()) + ")")
    << "</div>";
  h << "<h2>Bounds (expect:)</h2><table id=\"bounds\"><tr><th>figure</th><th>value</th>"
       "<th>bound</th></tr>";
  for (const auto& [key, bound] : ls.expect.max) {
    const auto it = ev.figures.find(key);
    const bool budget = key == "compute_seconds";  // reported, never a verdict
    const bool have = it != ev.figures.end();
    const bool ok = have && it->second <= bound;
    h << "<tr><td>" << html_text(key) << (budget ? " (a budget, not a verdict)" : "")
      << "</td><td class=\""
      << (budget || !have ? ""
          : ok            ? "ok"
                          : "miss")
      << "\">" << (have ? sig3(it->second) : std::string("—")) << "</td><td>&le; " << sig3(bound)
      << "</td></tr>";
  }
  h << "</table>";
  // What the run was asked for: the command line's overrides and every parameter it used.
  h << "<details><summary>parameters" << (ls.overrides.empty() ? "" : " (with --set)")
    << "</summary>";
  if (!ls.overrides.empty()) {
    h << "<p>overrides:";
    for (const auto& o : ls.overrides) h << " <code>" << html_text(o) << "</code>";
    h << "</p>";
  }
  h << params_html_table(ls.pipeline, ls.setup) << "</details>";
  if (training) {
    h << "<h2>The demonstration, as a trainer scores it</h2><p id=\"training\"><b>"
      << sig3(training->score) << " / 100</b></p><ul>";
    for (const auto& hint : training->hints) h << "<li>" << html_text(hint) << "</li>";
    h << "</ul><pre>" << html_text(training_text(*training)) << "</pre>";
  }
  if (!r.warnings.empty()) {
    h << "<h2>Warnings</h2><ul>";
    for (const auto& w : r.warnings) h << "<li>" << html_text(w) << "</li>";
    h << "</ul>";
  }
  h << "<h2>Metrics (mm, distances to the true curve)</h2><table><tr><th>path</th><th>max</th>"
       "<th>mean</th><th>rms</th><th>points</th></tr>";
  auto row = [&](const char* n, const ErrorStats& e) {
    if (!e.present) return;
    h << "<tr><td>" << n << "</td><td>" << sig3(e.max_mm) << "</td><td>" << sig3(e.mean_mm)
      << "</td><td>" << sig3(e.rms_mm) << "</td><td>" << e.points << "</td></tr>";
  };
  row("demonstrated", ev.demonstrated);
  row("filtered (Kalman RTS)", ev.filtered);
  row("path-only reconstruction", ev.path_only);
  row("registered to the scan", ev.registered);
  row("scan corner points (within 5 mm)", ev.scan_edges);
  row("reconstructed", ev.reconstructed);
  row("executed initial (test run, vs the offset curve)", ev.executed_initial);
  row("executed corrected", ev.executed_corrected);
  row("self-consistency initial (tracker vs targets)", ev.self_initial);
  row("self-consistency corrected (tracker vs targets)", ev.self_corrected);
  h << "</table><p>orientation: max " << sig3(ev.orientation_max_deg) << "°, mean "
    << sig3(ev.orientation_mean_deg) << "°; compute " << sig3(r.compute_seconds) << " s; simulated "
    << sig3(r.simulated_seconds) << " s</p>";
  for (const auto& m : ev.misses) h << "<p>missed: " << html_text(m) << "</p>";
  for (const auto& t : ev.timing) h << "<p>timing: " << html_text(t) << "</p>";
  // The cell's calibrations: where each came from, its residual, and on the twin its error.
  h << "<h2>Calibrations</h2><table><tr><th>calibration</th><th>source</th><th>residual (mm "
       "RMS)</th><th>error against the truth (mm)</th></tr>";
  auto cal = [&](const char* name, bool in_run, std::optional<double> rms,
                 std::optional<double> error) {
    h << "<tr><td>" << name << "</td><td>" << (in_run ? "calibrated in the run" : "given")
      << "</td><td>" << (rms ? sig3(*rms) : "") << "</td><td>" << (error ? sig3(*error) : "")
      << "</td></tr>";
  };
  auto rms_of = [](const auto& c) -> std::optional<double> {
    if (!c) return std::nullopt;
    return c->rms_residual_m * 1e3;
  };
  cal("robot–tracker", !ls.setup.robot_calibration, r.robot_calibration.rms_position_m * 1e3,
      std::nullopt);
  cal("tool TCP", r.tool_calibration.has_value(), rms_of(r.tool_calibration), ev.tool_tcp_error_mm);
  cal("scanner mount (at the stand-off)", r.scanner_calibration.has_value(),
      r.scanner_calibration ? std::optional<double>(r.scanner_calibration->rms_m * 1e3)
                            : std::nullopt,
      ev.scanner_mount_error ? std::optional<double>(ev.scanner_mount_error->at_standoff_mm)
                             : std::nullopt);
  cal("pen tip", r.pen_calibration.has_value(), rms_of(r.pen_calibration), ev.pen_tip_error_mm);
  h << "</table>";
  h << "<h2>Stages (wall seconds)</h2><div id=\"stages\" class=\"chart\"></div>"
       "<details><summary>table</summary><table><tr><th>stage</th><th>seconds</th><th>kind</th>"
       "</tr>";
  for (const auto& s : r.stages)
    h << "<tr><td>" << html_text(s.name) << "</td><td>" << sig3(s.seconds) << "</td><td>"
      << (s.compute ? "compute" : "motion / operator") << "</td></tr>";
  h << "</table></details>";
  if (!r.scan_views.empty()) {
    h << "<h2>Scan views</h2><table><tr><th>scan</th><th>planned tilt (deg)</th>"
         "<th>used tilt (deg)</th><th>turn about the axis (deg)</th><th>tilt swung (deg)</th>"
         "<th>stand-off (mm)</th><th>sight of the face beside the path (planned 1)</th>"
         "<th>merge ICP: RMS as "
         "tracked / after (mm), move (mm)</th><th>scanner pose error (truth): mm, deg, mm at "
         "the standoff</th></tr>";
    for (std::size_t k = 0; k < r.scan_views.size(); ++k) {
      const core::ScanView& v = r.scan_views[k];
      h << "<tr><td>" << k << "</td><td>" << sig3(v.planned_tilt_rad * 180.0 / M_PI) << "</td><td>"
        << sig3(v.tilt_rad * 180.0 / M_PI) << "</td><td>" << sig3(v.spin_rad * 180.0 / M_PI)
        << "</td><td>" << sig3(v.swing_rad * 180.0 / M_PI) << "</td><td>"
        << sig3(v.standoff_m * 1e3) << "</td><td>" << sig3(v.side_view) << "</td><td>";
      if (k > 0 && k < r.scans.size() && r.scans[k].merge_tracked_rms_m > 0.0) {
        const core::Scan& sc = r.scans[k];
        h << sig3(sc.merge_tracked_rms_m * 1e3) << " / " << sig3(sc.merge_rms_m * 1e3) << ", "
          << sig3(sc.merge_move_m * 1e3) << (sc.merge_applied ? " (applied)" : " (not applied)");
      } else {
        h << (k == 0 ? "reference" : "off");
      }
      h << "</td><td>";
      if (k < ev.scan_poses.size())
        h << sig3(ev.scan_poses[k].position_mm) << ", " << sig3(ev.scan_poses[k].angle_deg) << ", "
          << sig3(ev.scan_poses[k].at_standoff_mm);
      h << "</td></tr>";
    }
    h << "</table>";
  }
  if (!ev.tracker_views.empty()) {
    h << "<h2>Tracker (twin): partly hidden marker views</h2><table><tr><th>body</th>"
         "<th>partly hidden (share of its marker views)</th><th>rays dropped by the "
         "reconstruction</th></tr>";
    for (const auto& v : ev.tracker_views)
      h << "<tr><td>" << html_text(v.body) << "</td><td>" << sig3(100.0 * v.partly_hidden)
        << " %</td><td>" << sig3(100.0 * v.rays_dropped) << " %</td></tr>";
    h << "</table>";
  }
  h << "<h2>3D view (mm, tracker frame)</h2><div id=\"v3d\" class=\"plot\"></div>"
    << "<h2>Error along the path</h2><div id=\"err\" class=\"plot\"></div>";
  if (!ev.orientation_deg.empty())
    h << "<h2>Orientation error along the path</h2><div id=\"ori\" class=\"plot\"></div>";
  h << "<h2>Depth images</h2>";
  for (std::size_t k = 0; k < context.depth_previews.size(); ++k) {
    // The preview's colours run from its nearest depth (red) to its farthest (blue).
    int lo = 1 << 30, hi = 0;
    if (k < r.scans.size())
      for (auto d : r.scans[k].frame.depth_mm)
        if (d > 0) lo = std::min<int>(lo, d), hi = std::max<int>(hi, d);
    h << "<figure><img alt=\"depth of scan " << k << "\" src=\"data:image/png;base64,"
      << base64(file_bytes(context.depth_previews[k])) << "\"><figcaption>scan " << k
      << "<div class=\"scale\"></div><span>" << (hi > 0 ? std::to_string(lo) : "")
      << " mm</span><span style=\"float:right\">" << (hi > 0 ? std::to_string(hi) : "")
      << " mm</span></figcaption></figure>";
  }
  if (!context.program.empty())
    h << "<h2>Robot program</h2><details><summary>the final program (JBI)</summary><pre "
         "id=\"program\">"
      << html_text(context.program) << "</pre></details>";
  if (!context.outputs.empty()) {
    h << "<h2>Output files</h2><ul id=\"outputs\">";
    for (const auto& f : context.outputs)
      h << "<li><a href=\"" << html_text(f) << "\">" << html_text(f) << "</a></li>";
    h << "</ul>";
  }
  // Target frame normals as short segments (every 5th).
  std::string fx, fy, fz;
  for (std::size_t i = 0; i < r.targets.size(); i += 5) {
    const Eigen::Vector3d a = r.targets[i].translation() * 1e3;
    const Eigen::Vector3d b = a - 15.0 * r.targets[i].linear().col(2);
    for (const auto& [s, v] : {std::pair{&fx, Eigen::Vector2d(a.x(), b.x())},
                               std::pair{&fy, Eigen::Vector2d(a.y(), b.y())},
                               std::pair{&fz, Eigen::Vector2d(a.z(), b.z())}})
      *s += short_number(v[0]) + "," + short_number(v[1]) + ",null,";
  }
  core::Points demo;
  for (const auto& t : r.demonstrated)
    if (t.valid) demo.push_back(t.position);
  auto tcp = [&](const char* run) {
    const auto it = rec.tcp().find(run);
    return it == rec.tcp().end() ? core::Points{} : it->second;
  };
  // One colour per path, the same in every plot.
  const char* const kTrue = "black";
  const char* const kDemonstrated = "#ff7f0e";
  const char* const kReconstructed = "#1f77b4";
  const char* const kInitial = "#d62728";
  const char* const kCorrected = "#2ca02c";
  // The scanner's views (its optical axis, 100 mm) and the robot base's axes (200 mm), as the
  // pipeline measured them.
  std::string vx, vy, vz;
  auto segment = [](std::string& s, double a, double b) {
    s += short_number(a) + "," + short_number(b) + ",null,";
  };
  auto line = [&](std::string& x, std::string& y, std::string& z, const Eigen::Vector3d& a,
                  const Eigen::Vector3d& b) {
    segment(x, a.x(), b.x()), segment(y, a.y(), b.y()), segment(z, a.z(), b.z());
  };
  for (const auto& s : r.scans) {
    const Eigen::Vector3d o = 1e3 * s.T_tracker_scanner.translation();
    line(vx, vy, vz, o, o + 100.0 * s.T_tracker_scanner.linear().col(2));
  }
  std::string bx, by, bz;
  const Eigen::Isometry3d& B = r.robot_calibration.T_tracker_base;
  for (int a = 0; a < 3; ++a)
    line(bx, by, bz, 1e3 * B.translation(), 1e3 * B.translation() + 200.0 * B.linear().col(a));
  h << "<script>\nconst L=(n,p,c,m)=>Object.assign({type:'scatter3d',mode:m||'lines',name:n,"
       "line:{color:c,width:4},marker:{size:1.5,color:c}},p);\nPlotly.newPlot('v3d',[";
  for (const ReportMesh& m : context.meshes) {
    std::string i, j, k;
    for (std::size_t f = 0; f + 2 < m.faces.size(); f += 3) {
      for (auto [s, v] : {std::pair{&i, m.faces[f]}, std::pair{&j, m.faces[f + 1]},
                          std::pair{&k, m.faces[f + 2]}}) {
        if (!s->empty()) s->push_back(',');
        s->append(std::to_string(v));
      }
    }
    h << "Object.assign({type:'mesh3d',name:'" << html_text(m.name) << "',color:'" << m.colour
      << "',opacity:0.35,showlegend:true,i:[" << i << "],j:[" << j << "],k:[" << k << "]},{"
      << xyz_arrays(m.vertices) << "}),";
  }
  h << "L('cloud',{" << xyz_arrays(r.cloud.points, 20000) << "},'#bbb','markers'),L('true curve',{"
    << xyz_arrays(truth.points) << "},'" << kTrue << "'),L('demonstrated',{"
    << xyz_arrays(demo, 4000) << "},'" << kDemonstrated << "'),L('reconstructed',{"
    << xyz_arrays(r.reconstructed) << "},'" << kReconstructed << "'),"
    << "L('executed initial (test run)',{" << xyz_arrays(tcp("test run"), 4000) << "},'" << kInitial
    << "'),L('executed corrected',{" << xyz_arrays(tcp("final run"), 4000) << "},'" << kCorrected
    << "'),L('target normals',{x:[" << fx << "],y:[" << fy << "],z:[" << fz
    << "]},'purple'),L('scanner views (optical axis)',{x:[" << vx << "],y:[" << vy << "],z:[" << vz
    << "]},'#8c564b'),L('robot base (x, y, z)',{x:[" << bx << "],y:[" << by << "],z:[" << bz
    << "]},'#7f7f7f')],{scene:{aspectmode:'data'},margin:{l:0,r:0,t:0,b:0}});\n";
  h << "Plotly.newPlot('stages',[{type:'bar',orientation:'h',y:[";
  for (std::size_t s = 0; s < r.stages.size(); ++s)
    h << (s ? "," : "") << "'" << html_text(r.stages[s].name) << "'";
  h << "],x:[";
  for (std::size_t s = 0; s < r.stages.size(); ++s)
    h << (s ? "," : "") << short_number(r.stages[s].seconds);
  h << "],marker:{color:[";
  for (std::size_t s = 0; s < r.stages.size(); ++s)
    h << (s ? "," : "") << (r.stages[s].compute ? "'#1f77b4'" : "'#bbb'");
  h << "]}}],{margin:{l:160,r:10,t:10,b:30},yaxis:{autorange:'reversed'},xaxis:{title:"
       "'seconds (blue: the pipeline\\'s compute, grey: the cell moving or the operator)'}});\n";
  h << "const E=(n,e,c)=>({type:'scatter',mode:'lines',name:n,x:e[0],y:e[1],line:{color:c}});"
       "\nPlotly.newPlot('err',[";
  auto err = [&](const char* n, const ErrorStats& e, const char* colour) {
    if (e.present)
      h << "E('" << n << "',[" << series(e.arc_mm) << "," << series(e.error_mm) << "],'" << colour
        << "'),";
  };
  err("demonstrated", ev.demonstrated, kDemonstrated);
  err("reconstructed", ev.reconstructed, kReconstructed);
  err("executed initial", ev.executed_initial, kInitial);
  err("executed corrected", ev.executed_corrected, kCorrected);
  h << "],{xaxis:{title:'along the true curve (mm)'},yaxis:{title:'distance to the true curve "
       "(mm)'}});\n";
  if (!ev.orientation_deg.empty()) {
    // Each target's assigned normal against the true one, where the target is along the true
    // curve (the error plot's axis).
    std::vector<double> arc(ev.orientation_deg.size(), 0.0);
    for (std::size_t i = 0; i < arc.size() && i < r.targets.size() && !truth.points.empty(); ++i)
      arc[i] =
          1e3 * core::closest_on_polyline(r.targets[i].translation(), truth.points).arc_length_m;
    h << "Plotly.newPlot('ori',[E('targets',[" << series(arc) << "," << series(ev.orientation_deg)
      << "],'purple')],{xaxis:{title:'along the true curve (mm)'},yaxis:{title:'normal error "
         "(deg)'}});\n";
  }
  h << "</script></body></html>\n";
  return h.str();
}

}  // namespace tracetwin::tools

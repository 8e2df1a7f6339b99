// Draws auv_pool episodes recorded by record_auv as an SVG, in the manner of the paper's
// Fig. 6: one panel per episode in a grid (2 x 2 for 4), each with the pool and its walls,
// the obstacles, the start, the goal circle, the path, the hull at the start and at the
// end, and a caption. A bare cac_env_describe JSON (no "poses") draws the layout with the
// vehicle at its current pose and its range-finder beams.
//
// usage: draw_auv OUT.svg EPISODE.json [EPISODE.json ...]
//
// The SVG is written to OUT.svg.tmp and renamed; the folder of OUT.svg is created when
// missing. Invalid input (unreadable file, bad JSON, a missing or mistyped field) is reported
// with the file and the field, exit status 1; bad usage exits 2. It takes no number, so it
// needs none of examples/example_util.h, and does not link the library.
#include <getopt.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

namespace {

using nlohmann::json;

constexpr double kPanel = 420.0;   // panel width and height of the pool drawing, px
constexpr double kMargin = 16.0;   // around the pool drawing inside a panel
constexpr double kCaption = 28.0;  // caption band below the drawing
constexpr double kGap = 12.0;      // between panels

struct InputError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// ---- validated access ---------------------------------------------------------------------

const json &field(const json &obj, const char *key, const std::string &path) {
    if (!obj.is_object())
        throw InputError("field '" + (path.empty() ? "<root>" : path) + "' is not an object");
    auto it = obj.find(key);
    if (it == obj.end())
        throw InputError("missing field '" + (path.empty() ? "" : path + ".") + key + "'");
    return *it;
}

std::string join(const std::string &path, const char *key) {
    return path.empty() ? std::string(key) : path + "." + key;
}

double number(const json &v, const std::string &path) {
    if (!v.is_number()) throw InputError("field '" + path + "' is not a number");
    const double d = v.get<double>();
    if (!std::isfinite(d)) throw InputError("field '" + path + "' is not finite");
    return d;
}

double number(const json &obj, const char *key, const std::string &path) {
    return number(field(obj, key, path), join(path, key));
}

double positive(const json &obj, const char *key, const std::string &path) {
    const double d = number(obj, key, path);
    if (!(d > 0)) throw InputError("field '" + join(path, key) + "' must be > 0");
    return d;
}

const json &array(const json &obj, const char *key, const std::string &path) {
    const json &v = field(obj, key, path);
    if (!v.is_array()) throw InputError("field '" + join(path, key) + "' is not an array");
    return v;
}

// ---- the model of one panel -------------------------------------------------------------

struct Box {
    double x, y, length, width, yaw;
};
struct Pose {
    double x, y, yaw;
};
struct Beam {
    double angle, range;
};

struct Panel {
    std::string source;
    double half = 5, wall = 1;
    std::vector<Box> obstacles;
    double start_x = 0, start_y = 0;
    double goal_x = 0, goal_y = 0, goal_radius = 0;
    double hull_length = 0, hull_width = 0;
    std::vector<Pose> poses;  // at least one
    std::vector<Beam> beams;  // bare describe only
    bool episode = false;     // from record_auv (else a bare describe)
    std::string outcome;
    long long steps = 0;
    bool has_seed = false, has_corner = false;
    unsigned long long seed = 0;
    long long corner = -1;
};

void read_layout(const json &layout, const std::string &path, Panel &p) {
    if (!layout.is_object())
        throw InputError("field '" + (path.empty() ? "<root>" : path) + "' is not an object");
    const json &pool = field(layout, "pool", path);
    p.half = positive(pool, "half_size", join(path, "pool"));
    p.wall = number(pool, "wall_thickness", join(path, "pool"));
    if (p.wall < 0) throw InputError("field '" + join(path, "pool.wall_thickness") + "' < 0");
    const json &obs = array(layout, "obstacles", path);
    for (size_t i = 0; i < obs.size(); ++i) {
        const std::string at = join(path, "obstacles") + "[" + std::to_string(i) + "]";
        Box b;
        b.x = number(obs[i], "x", at);
        b.y = number(obs[i], "y", at);
        b.length = positive(obs[i], "length", at);
        b.width = positive(obs[i], "width", at);
        b.yaw = number(obs[i], "yaw", at);
        p.obstacles.push_back(b);
    }
    const json &start = field(layout, "start", path);
    p.start_x = number(start, "x", join(path, "start"));
    p.start_y = number(start, "y", join(path, "start"));
    const json &goal = field(layout, "goal", path);
    p.goal_x = number(goal, "x", join(path, "goal"));
    p.goal_y = number(goal, "y", join(path, "goal"));
    p.goal_radius = positive(goal, "radius", join(path, "goal"));
    const json &vehicle = field(layout, "vehicle", path);
    const std::string vp = join(path, "vehicle");
    p.hull_length = positive(vehicle, "length", vp);
    p.hull_width = positive(vehicle, "width", vp);
    p.poses.push_back(
        {number(vehicle, "x", vp), number(vehicle, "y", vp), number(vehicle, "yaw", vp)});
    if (layout.contains("steps")) {
        const json &steps = layout.at("steps");
        if (!steps.is_number_unsigned())
            throw InputError("field '" + join(path, "steps") + "' is not a non-negative integer");
        p.steps = steps.get<long long>();
    }
}

Panel read_panel(const std::string &file) {
    std::error_code ec;
    if (std::filesystem::is_directory(file, ec)) throw InputError("is a directory");
    std::ifstream in(file, std::ios::binary);
    if (!in) throw InputError("cannot open the file");
    std::ostringstream text;
    text << in.rdbuf();
    if (in.bad()) throw InputError("cannot read the file");
    const json doc = json::parse(text.str());  // json::parse_error on bad JSON
    if (!doc.is_object()) throw InputError("the top level is not an object");

    Panel p;
    p.source = file;
    if (!doc.contains("layout")) {  // a bare cac_env_describe JSON
        if (!doc.contains("pool"))
            throw InputError("missing field 'layout' (or, for a bare describe JSON, 'pool')");
        read_layout(doc, "", p);
        if (doc.contains("beams")) {
            const json &beams = array(doc, "beams", "");
            for (size_t i = 0; i < beams.size(); ++i) {
                const std::string at = "beams[" + std::to_string(i) + "]";
                p.beams.push_back({number(beams[i], "angle", at), number(beams[i], "range", at)});
            }
        }
        return p;
    }
    p.episode = true;
    read_layout(doc.at("layout"), "layout", p);
    const json &poses = array(doc, "poses", "");
    if (poses.empty()) throw InputError("field 'poses' is empty");
    p.poses.clear();
    for (size_t i = 0; i < poses.size(); ++i) {
        const std::string at = "poses[" + std::to_string(i) + "]";
        const json &row = poses[i];
        if (!row.is_array() || row.size() < 3)
            throw InputError("field '" + at + "' is not an array [x, y, yaw]");
        p.poses.push_back(
            {number(row[0], at + "[0]"), number(row[1], at + "[1]"), number(row[2], at + "[2]")});
    }
    const json &outcome = field(doc, "outcome", "");
    if (!outcome.is_string()) throw InputError("field 'outcome' is not a string");
    p.outcome = outcome.get<std::string>();
    const json &steps = field(doc, "steps", "");
    if (!steps.is_number_unsigned() || steps.get<unsigned long long>() > (1ULL << 40))
        throw InputError("field 'steps' is not a non-negative integer");
    p.steps = steps.get<long long>();
    if (static_cast<unsigned long long>(p.steps) + 1 != poses.size())
        throw InputError("field 'poses' has " + std::to_string(poses.size()) +
                         " rows, 'steps' + 1 = " + std::to_string(p.steps + 1) + " expected");
    if (doc.contains("seed")) {
        if (!doc.at("seed").is_number_unsigned())
            throw InputError("field 'seed' is not a non-negative integer");
        p.has_seed = true;
        p.seed = doc.at("seed").get<unsigned long long>();
    }
    if (doc.contains("corner")) {
        if (!doc.at("corner").is_number_integer())
            throw InputError("field 'corner' is not an integer");
        p.corner = doc.at("corner").get<long long>();
        p.has_corner = p.corner >= 0;
    }
    return p;
}

// ---- SVG ----------------------------------------------------------------------------------

std::string escape(const std::string &s) {
    std::string out;
    for (char c : s) {
        switch (c) {
            case '&':
                out += "&amp;";
                break;
            case '<':
                out += "&lt;";
                break;
            case '>':
                out += "&gt;";
                break;
            case '"':
                out += "&quot;";
                break;
            case '\'':
                out += "&apos;";
                break;
            default:
                // XML 1.0 forbids most control characters, even escaped.
                if (static_cast<unsigned char>(c) >= 0x20 || c == '\t') out += c;
        }
    }
    return out;
}

std::string fmt(double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.2f", std::abs(v) < 0.005 ? 0.0 : v);
    return buf;
}

// World (metres, y up) to panel pixels (y down).
struct Frame {
    double ox, oy, scale, extent;
    double X(double x) const { return ox + kMargin + (x + extent) * scale; }
    double Y(double y) const { return oy + kMargin + (extent - y) * scale; }
    std::string pt(double x, double y) const { return fmt(X(x)) + "," + fmt(Y(y)); }
};

// Corners of a length x width rectangle centred at (x, y), its length along yaw.
std::string rect_points(const Frame &f, double x, double y, double length, double width,
                        double yaw) {
    const double c = std::cos(yaw), s = std::sin(yaw);
    const double hx[4] = {0.5, -0.5, -0.5, 0.5}, hy[4] = {0.5, 0.5, -0.5, -0.5};
    std::string pts;
    for (int k = 0; k < 4; ++k) {
        const double lx = hx[k] * length, ly = hy[k] * width;
        if (k) pts += ' ';
        pts += f.pt(x + c * lx - s * ly, y + s * lx + c * ly);
    }
    return pts;
}

std::string hull(const Frame &f, const Panel &p, const Pose &q, const char *cls,
                 const char *colour) {
    std::string s = "<g class=\"" + std::string(cls) + "\">";
    s += "<polygon points=\"" + rect_points(f, q.x, q.y, p.hull_length, p.hull_width, q.yaw) +
         "\" fill=\"none\" stroke=\"" + colour + "\" stroke-width=\"1.6\"/>";
    const double nose = 0.5 * p.hull_length;  // heading tick from the centre to the bow
    s += "<line x1=\"" + fmt(f.X(q.x)) + "\" y1=\"" + fmt(f.Y(q.y)) + "\" x2=\"" +
         fmt(f.X(q.x + nose * std::cos(q.yaw))) + "\" y2=\"" +
         fmt(f.Y(q.y + nose * std::sin(q.yaw))) + "\" stroke=\"" + colour +
         "\" stroke-width=\"1.6\"/></g>\n";
    return s;
}

std::string caption(const Panel &p) {
    std::string c;
    if (p.episode) {
        if (p.has_corner) c += "corner " + std::to_string(p.corner) + ": ";
        c += p.outcome + ", " + std::to_string(p.steps) + " steps";
        if (p.has_seed) c += " (seed " + std::to_string(p.seed) + ")";
    } else {
        c = "layout, step " + std::to_string(p.steps);
    }
    return c;
}

std::string draw_panel(const Panel &p, double ox, double oy) {
    Frame f;
    f.ox = ox;
    f.oy = oy;
    f.extent = p.half + p.wall;
    f.scale = (kPanel - 2 * kMargin) / (2 * f.extent);
    const double outer = p.half + p.wall;
    std::ostringstream s;
    s << "<g class=\"panel\" data-source=\"" << escape(p.source) << "\">\n";
    s << "<rect x=\"" << fmt(ox) << "\" y=\"" << fmt(oy) << "\" width=\"" << fmt(kPanel)
      << "\" height=\"" << fmt(kPanel + kCaption)
      << "\" fill=\"white\" stroke=\"#999\" stroke-width=\"1\"/>\n";
    // Walls: the outer square in concrete grey, the water inside.
    s << "<rect class=\"walls\" x=\"" << fmt(f.X(-outer)) << "\" y=\"" << fmt(f.Y(outer))
      << "\" width=\"" << fmt(2 * outer * f.scale) << "\" height=\"" << fmt(2 * outer * f.scale)
      << "\" fill=\"#8c8c8c\"/>\n";
    s << "<rect class=\"pool\" x=\"" << fmt(f.X(-p.half)) << "\" y=\"" << fmt(f.Y(p.half))
      << "\" width=\"" << fmt(2 * p.half * f.scale) << "\" height=\"" << fmt(2 * p.half * f.scale)
      << "\" fill=\"#d6eaf5\" stroke=\"#333\" stroke-width=\"1\"/>\n";
    // Goal region.
    s << "<circle class=\"goal\" cx=\"" << fmt(f.X(p.goal_x)) << "\" cy=\"" << fmt(f.Y(p.goal_y))
      << "\" r=\"" << fmt(p.goal_radius * f.scale)
      << "\" fill=\"#2ca02c\" fill-opacity=\"0.25\" stroke=\"#2ca02c\" stroke-width=\"1.5\"/>\n";
    s << "<circle cx=\"" << fmt(f.X(p.goal_x)) << "\" cy=\"" << fmt(f.Y(p.goal_y))
      << "\" r=\"3\" fill=\"#2ca02c\"/>\n";
    // Obstacles.
    for (const Box &b : p.obstacles)
        s << "<polygon class=\"obstacle\" points=\""
          << rect_points(f, b.x, b.y, b.length, b.width, b.yaw)
          << "\" fill=\"#e07b39\" stroke=\"#7a3b12\" stroke-width=\"1\"/>\n";
    // Range-finder beams of a bare describe.
    const Pose &first = p.poses.front(), &last = p.poses.back();
    for (const Beam &b : p.beams) {
        const double a = first.yaw + b.angle;
        s << "<line class=\"beam\" x1=\"" << fmt(f.X(first.x)) << "\" y1=\"" << fmt(f.Y(first.y))
          << "\" x2=\"" << fmt(f.X(first.x + b.range * std::cos(a))) << "\" y2=\""
          << fmt(f.Y(first.y + b.range * std::sin(a)))
          << "\" stroke=\"#d62728\" stroke-opacity=\"0.5\" stroke-width=\"0.8\"/>\n";
    }
    // Path.
    if (p.poses.size() > 1) {
        s << "<polyline class=\"path\" fill=\"none\" stroke=\"#1f4fb4\" stroke-width=\"1.8\" "
             "stroke-linejoin=\"round\" points=\"";
        for (size_t i = 0; i < p.poses.size(); ++i)
            s << (i ? " " : "") << f.pt(p.poses[i].x, p.poses[i].y);
        s << "\"/>\n";
    }
    // Start marker, then the hull at the start and at the end.
    s << "<circle class=\"start\" cx=\"" << fmt(f.X(p.start_x)) << "\" cy=\"" << fmt(f.Y(p.start_y))
      << "\" r=\"5\" fill=\"#1f4fb4\" stroke=\"white\" "
      << "stroke-width=\"1.5\"/>\n";
    s << hull(f, p, first, "hull-start", "#000");
    if (p.poses.size() > 1)
        s << hull(f, p, last, "hull-end", p.outcome == "collision" ? "#d62728" : "#000");
    s << "<text class=\"caption\" x=\"" << fmt(ox + kPanel / 2) << "\" y=\""
      << fmt(oy + kPanel + kCaption / 2 + 2)
      << "\" text-anchor=\"middle\" dominant-baseline=\"middle\" font-family=\"sans-serif\" "
         "font-size=\"15\">"
      << escape(caption(p)) << "</text>\n";
    s << "</g>\n";
    return s.str();
}

std::string draw(const std::vector<Panel> &panels) {
    const size_t n = panels.size();
    size_t cols = static_cast<size_t>(std::ceil(std::sqrt(static_cast<double>(n))));
    if (cols == 0) cols = 1;
    const size_t rows = (n + cols - 1) / cols;
    const double w = kGap + cols * (kPanel + kGap);
    const double h = kGap + rows * (kPanel + kCaption + kGap);
    std::ostringstream s;
    s << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"" << fmt(w)
      << "\" height=\"" << fmt(h) << "\" viewBox=\"0 0 " << fmt(w) << " " << fmt(h) << "\">\n"
      << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
    for (size_t i = 0; i < n; ++i)
        s << draw_panel(panels[i], kGap + (i % cols) * (kPanel + kGap),
                        kGap + (i / cols) * (kPanel + kCaption + kGap));
    s << "</svg>\n";
    return s.str();
}

bool write_atomically(const std::string &path, const std::string &text) {
    const std::string tmp = path + ".tmp";
    {
        std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
        if (!out) {
            std::cerr << "draw_auv: cannot create " << tmp << "\n";
            return false;
        }
        out << text;
        out.close();
        if (!out) {
            std::cerr << "draw_auv: cannot write " << tmp << "\n";
            std::remove(tmp.c_str());
            return false;
        }
    }
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
        std::cerr << "draw_auv: cannot rename " << tmp << " to " << path << "\n";
        std::remove(tmp.c_str());
        return false;
    }
    return true;
}

void usage(std::ostream &to) {
    to << "usage: draw_auv [--help] OUT.svg EPISODE.json [EPISODE.json ...]\n"
          "  EPISODE.json  written by tools/record_auv, or a bare cac_env_describe JSON;\n"
          "                one panel each, in a grid\n"
          "  --help        this text\n";
}

}  // namespace

int main(int argc, char **argv) {
    static const option longopts[] = {{"help", no_argument, nullptr, 'h'},
                                      {nullptr, 0, nullptr, 0}};
    int opt;
    while ((opt = getopt_long(argc, argv, "h", longopts, nullptr)) != -1) {
        if (opt == 'h') {
            usage(std::cout);
            return 0;
        }
        usage(std::cerr);
        return 2;
    }
    if (argc - optind < 2) {
        usage(std::cerr);
        return 2;
    }
    const std::string out = argv[optind];
    std::vector<Panel> panels;
    for (int i = optind + 1; i < argc; ++i) {
        try {
            panels.push_back(read_panel(argv[i]));
        } catch (const json::exception &e) {  // parse errors, type errors
            std::cerr << "draw_auv: " << argv[i] << ": invalid JSON: " << e.what() << "\n";
            return 1;
        } catch (const std::exception &e) {
            std::cerr << "draw_auv: " << argv[i] << ": " << e.what() << "\n";
            return 1;
        }
    }
    try {
        const std::filesystem::path folder = std::filesystem::path(out).parent_path();
        std::error_code ec;
        if (!folder.empty() && !std::filesystem::create_directories(folder, ec) && ec) {
            std::cerr << "draw_auv: cannot create folder " << folder.string() << ": "
                      << ec.message() << "\n";
            return 1;
        }
        if (!write_atomically(out, draw(panels))) return 1;
    } catch (const std::exception &e) {
        std::cerr << "draw_auv: " << e.what() << "\n";
        return 1;
    }
    std::cout << "wrote " << out << " (" << panels.size() << " panel"
              << (panels.size() == 1 ? "" : "s") << ")\n";
    return 0;
}

// An output directory's earlier run: what of it is drift's, and removing only that.
#include "drift/run_directory.hpp"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "drift/error.hpp"
#include "drift/scene.hpp"

namespace drift {

namespace fs = std::filesystem;

namespace {

/// Files inside drift's folders: a fixed prefix and suffix around a step number.
struct Pattern {
  const char* prefix;
  const char* suffix;
};

bool matches(const std::string& name, const Pattern& p) {
  const std::size_t a = std::strlen(p.prefix), b = std::strlen(p.suffix);
  if (name.size() < a + b || name.compare(0, a, p.prefix) != 0 ||
      name.compare(name.size() - b, b, p.suffix) != 0)
    return false;
  for (std::size_t i = a; i < name.size() - b; ++i)
    if (!(std::isdigit(static_cast<unsigned char>(name[i])) || name[i] == '_')) return false;
  return true;
}

const Pattern kFrames[] = {{"frame_", ".png"}};
const Pattern kPvtu[] = {{"particles_", ".pvtu"}, {"particles_", ".vtu"}, {"decomposition_", ".vtu"}};
const Pattern kField[] = {{"field_", ".vti"}, {"field", ".pvd"}};
const Pattern kCheckpoints[] = {{"checkpoint_", ".h5"}, {"checkpoint_", ".h5.tmp"}};

/// What the earlier run's config.toml names inside `dir`: its CSVs and its checkpoint
/// folder (relative names only; an absolute one lies outside the directory).
struct Named {
  std::vector<std::string> csvs;
  std::string checkpoints = "checkpoints";
};

Named named_by_config(const std::string& dir) {
  Named n;
  std::ifstream in(dir + "/config.toml");
  if (!in) return n;
  std::stringstream text;
  text << in.rdbuf();
  try {
    const Scene s = parse_scene(text.str(), dir + "/config.toml", {});
    for (const std::string& c : {s.initial_csv, s.final_csv}) {
      const fs::path p = fs::path(c).lexically_normal();
      if (!c.empty() && p.is_relative() && *p.begin() != "..") n.csvs.push_back(p.string());
    }
    const fs::path ck = fs::path(s.checkpoint_dir).lexically_normal();
    n.checkpoints = ck.is_relative() && !ck.empty() && *ck.begin() != ".." ? ck.string() : "";
  } catch (const std::exception&) {
    // A config.toml drift cannot read (another version's keys): the default names only.
  }
  return n;
}

template <std::size_t N>
std::vector<fs::path> files_in(const fs::path& folder, const Pattern (&patterns)[N]) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (std::any_of(std::begin(patterns), std::end(patterns), [&](const Pattern& p) { return matches(name, p); }))
      out.push_back(it->path());
  }
  return out;
}

void remove_file(const fs::path& p) {
  std::error_code ec;
  fs::remove(p, ec);
  if (ec) throw Error("--overwrite: cannot remove '" + p.string() + "': " + ec.message(), 3);
}

}  // namespace

const std::vector<std::string>& run_output_names() {
  static const std::vector<std::string> names = {
      "config.toml",      "summary.json",   "balance.csv",     "balance.png",
      "particles.h5part", "particles.xdmf2", "particles.xmf",  "particles.pvd",
      "decomposition.pvd", "movie.mp4",      "open_in_paraview.py", "frames",
      "pvtu",             "field"};
  return names;
}

std::vector<std::string> earlier_run_outputs(const std::string& dir) {
  std::vector<std::string> found;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return found;
  const fs::path d(dir);
  for (const std::string& name : run_output_names()) {
    const fs::path p = d / name;
    if (name == "frames") {
      if (!files_in(p, kFrames).empty()) found.push_back("frames/");
    } else if (name == "pvtu") {
      if (!files_in(p, kPvtu).empty()) found.push_back("pvtu/");
    } else if (name == "field") {
      if (!files_in(p, kField).empty()) found.push_back("field/");
    } else if (fs::is_regular_file(p, ec)) {
      found.push_back(name);
    }
  }
  const Named n = named_by_config(dir);
  for (const std::string& c : n.csvs)
    if (fs::is_regular_file(d / c, ec)) found.push_back(c);
  if (!n.checkpoints.empty() && !files_in(d / n.checkpoints, kCheckpoints).empty())
    found.push_back(n.checkpoints + "/");
  return found;
}

std::string earlier_run_message(const std::string& dir, const std::vector<std::string>& found) {
  std::string list;
  const std::size_t shown = std::min<std::size_t>(found.size(), 4);
  for (std::size_t i = 0; i < shown; ++i) list += (i ? ", " : "") + found[i];
  if (found.size() > shown) list += ", …";
  return "output directory '" + dir + "' holds an earlier run's outputs (" + list +
         "): give --overwrite to replace them (drift removes only its own files), --restart to continue "
         "that run, or another --out";
}

void remove_earlier_run(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return;
  const fs::path d(dir);
  const Named n = named_by_config(dir);  // before config.toml goes
  for (const std::string& c : n.csvs)
    if (fs::is_regular_file(d / c, ec)) remove_file(d / c);
  if (!n.checkpoints.empty()) {
    for (const fs::path& p : files_in(d / n.checkpoints, kCheckpoints)) remove_file(p);
  }
  for (const fs::path& p : files_in(d / "frames", kFrames)) remove_file(p);
  for (const fs::path& p : files_in(d / "pvtu", kPvtu)) remove_file(p);
  for (const fs::path& p : files_in(d / "field", kField)) remove_file(p);
  for (const std::string& name : run_output_names())
    if (fs::is_regular_file(d / name, ec)) remove_file(d / name);
}

}  // namespace drift

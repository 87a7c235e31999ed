#include "drift/output.hpp"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <vector>

#include <nlohmann/json.hpp>

#include "drift/error.hpp"
#include "drift/run_directory.hpp"
#include "drift/version.hpp"

namespace drift {

namespace fs = std::filesystem;

void prepare_output_dir(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir))
    throw Error("output directory '" + dir +
                "' cannot be created: " + (ec ? ec.message() : std::string("a file of that name exists")));
  const std::string probe = dir + "/.drift-write-test-" + std::to_string(::getpid());
  std::FILE* f = std::fopen(probe.c_str(), "w");
  if (!f) throw Error("output directory '" + dir + "' is not writable: " + std::strerror(errno));
  std::fclose(f);
  std::remove(probe.c_str());
}

std::string output_path(const std::string& out_dir, const std::string& key, const std::string& name,
                        const std::string& checkpoint_dir) {
  const std::string what = key + " = '" + name + "'";
  if (name.empty()) throw Error(what + ": an empty file name");
  const fs::path given(name);
  std::string path;
  if (given.is_absolute()) {
    path = given.lexically_normal().string();
    const fs::path dir = fs::path(path).parent_path();
    std::error_code ec;
    if (!fs::is_directory(dir, ec))
      throw Error(what + ": folder '" + dir.string() + "' does not exist");
    if (::access(dir.c_str(), W_OK) != 0)
      throw Error(what + ": folder '" + dir.string() + "' is not writable: " + std::strerror(errno));
  } else {
    const fs::path rel = given.lexically_normal();
    if (rel.empty() || *rel.begin() == ".." || rel == ".")
      throw Error(what + ": a relative name must stay inside the output folder '" + out_dir +
                  "' (give an absolute path to write elsewhere)");
    const std::string first = rel.begin()->string();
    const fs::path ckpt = fs::path(checkpoint_dir).lexically_normal();
    const std::vector<std::string>& own = run_output_names();
    bool drifts = std::find(own.begin(), own.end(), first) != own.end() ||
                  (!ckpt.is_absolute() && !ckpt.empty() && first == ckpt.begin()->string());
    if (drifts)
      throw Error(what + ": '" + first + "' is one of the run's own outputs; choose another name");
    path = (fs::path(out_dir) / rel).string();
  }
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw Error(what + ": '" + path + "' is a folder");
  return path;
}

void write_file_atomic(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw Error("cannot write '" + path + "': " + std::strerror(errno), 3);
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size() && std::fflush(f) == 0 &&
                  ::fsync(::fileno(f)) == 0;
  const int err = errno;
  if (std::fclose(f) != 0 || !ok) {
    std::remove(tmp.c_str());
    throw Error("cannot write '" + path + "': " + std::strerror(err), 3);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw Error("cannot rename '" + tmp + "' to '" + path + "': " + std::strerror(errno), 3);
}

void write_particles_csv(const std::string& path, const ParticleData& p) {
  std::string out = "id,x,y";
  for (const auto& name : p.attribute_names) out += "," + name;
  out += "\n";
  out.reserve(out.size() + p.size() * (48 + 25 * p.attributes.size()));
  char line[96];
  for (std::size_t i = 0; i < p.size(); ++i) {
    int n = std::snprintf(line, sizeof line, "%llu,%.17g,%.17g", static_cast<unsigned long long>(p.id[i]), p.x[i],
                          p.y[i]);
    out.append(line, std::size_t(n));
    for (const auto& a : p.attributes) {
      n = std::snprintf(line, sizeof line, ",%.17g", a[i]);
      out.append(line, std::size_t(n));
    }
    out += '\n';
  }
  write_file_atomic(path, out);
}

void write_load_csv(const std::string& path, const std::vector<LoadRecord>& h) {
  std::string out =
      "step,t,max_over_min,max_over_mean,balanced,step_seconds,balance_seconds,alive,released,removed\n";
  char line[256];
  for (const auto& r : h) {
    const double mm = r.min > 0 ? double(r.max) / double(r.min) : HUGE_VAL;
    const int n = std::snprintf(line, sizeof line, "%lld,%.10g,%.6g,%.6g,%d,%.6g,%.6g,%lld,%lld,%lld\n",
                                static_cast<long long>(r.step), r.t, mm, r.max_over_mean, r.balanced ? 1 : 0,
                                r.step_seconds, r.balance_seconds, static_cast<long long>(r.alive),
                                static_cast<long long>(r.released), static_cast<long long>(r.removed));
    out.append(line, std::size_t(n));
  }
  write_file_atomic(path, out);
}

double particle_steps(const std::vector<LoadRecord>& h, std::int64_t first_step) {
  double sum = 0;
  for (std::size_t i = 1; i < h.size(); ++i)
    if (h[i - 1].step >= first_step) sum += double(h[i - 1].alive) * double(h[i].step - h[i - 1].step);
  return sum;
}

std::string summary_json(const Engine& e, double wall, double setup, std::int64_t first_step) {
  MPI_Comm comm = e.comm();
  const int P = e.nranks();
  // Each phase's total: the slowest rank's and the sum over ranks (on rank 0).
  const auto reduce = [comm](const PhaseTimers& t, std::vector<double>* max, std::vector<double>* sum) {
    max->resize(kPhaseCount);
    sum->resize(kPhaseCount);
    MPI_Reduce(t.totals().data(), max->data(), kPhaseCount, MPI_DOUBLE, MPI_MAX, 0, comm);
    MPI_Reduce(t.totals().data(), sum->data(), kPhaseCount, MPI_DOUBLE, MPI_SUM, 0, comm);
  };
  std::vector<double> maxv, sumv, bmax, bsum;
  reduce(e.timers(), &maxv, &sumv);
  reduce(e.balance_exchange_timers(), &bmax, &bsum);
  const auto& ms = e.migration_stats();
  long long mig[4] = {ms.sent, ms.received, ms.messages, ms.node_copies}, migsum[4] = {0, 0, 0, 0};
  MPI_Reduce(mig, migsum, 4, MPI_LONG_LONG, MPI_SUM, 0, comm);
  long long held[2] = {ms.buffer_bytes, ms.buffer_bytes_peak}, held_max[2] = {0, 0};
  MPI_Reduce(held, held_max, 2, MPI_LONG_LONG, MPI_MAX, 0, comm);
  long long live = e.local_count(), lmax = 0, lmin = 0, lsum = 0;
  MPI_Reduce(&live, &lmax, 1, MPI_LONG_LONG, MPI_MAX, 0, comm);
  MPI_Reduce(&live, &lmin, 1, MPI_LONG_LONG, MPI_MIN, 0, comm);
  MPI_Reduce(&live, &lsum, 1, MPI_LONG_LONG, MPI_SUM, 0, comm);
  long long sorts = e.resort().sorts(), sorts_sum = 0;
  MPI_Reduce(&sorts, &sorts_sum, 1, MPI_LONG_LONG, MPI_SUM, 0, comm);
  if (e.rank() != 0) return "";

  const Scene& s = e.scene();
  const double steps = double(e.step() - first_step);
  nlohmann::json j;
  j["drift_version"] = DRIFT_VERSION;
  j["scene"] = s.source;
  j["backend"] = e.backend_name();
  j["device"] = e.device_name();
  j["ranks"] = P;
  j["decomposition"] = {{"px", e.grid().px()}, {"py", e.grid().py()}};
  j["particles"] = lsum;
  {
    const auto& h = e.load_history();
    const long long released = h.empty() ? 0 : h.back().released, removed = h.empty() ? 0 : h.back().removed;
    j["particle_counts"] = {{"initial", (long long)s.initial.count},
                            {"released", released},
                            {"removed", removed},
                            {"alive", lsum}};
  }
  j["steps"] = e.step() - first_step;
  j["first_step"] = first_step;
  j["last_step"] = e.step();
  j["dt"] = s.dt;
  j["final_time"] = e.time();
  j["precision"] = to_string(s.precision);
  {
    const CompensationJudgement& c = e.compensation_judgement();
    j["compensation"] = {{"used", e.compensates() ? "kahan" : "off"},
                         {"step", c.step},
                         {"spacing", c.spacing},
                         {"bits_kept", std::isfinite(c.bits) ? c.bits : 0.0},
                         {"bits_needed", c.needed}};
  }
  j["integrator"] = s.integrator;
  j["field"] = s.field_type;
  j["wall_seconds"] = wall;
  j["setup_seconds"] = setup;
  j["particle_steps_per_second"] = wall > 0 ? particle_steps(e.load_history(), first_step) / wall : 0.0;
  nlohmann::json phases;
  for (int p = 0; p < kPhaseCount; ++p) {
    const double mean = sumv[p] / P;
    phases[phase_name(Phase(p))] = {{"total_seconds_max", maxv[p]},
                                    {"total_seconds_mean", mean},
                                    {"per_step_seconds_max", steps > 0 ? maxv[p] / steps : 0.0},
                                    {"per_step_seconds_mean", steps > 0 ? mean / steps : 0.0}};
  }
  j["phases"] = phases;
  nlohmann::json migrate;
  for (Phase p : {Phase::pack, Phase::transfer, Phase::mpi, Phase::unpack, Phase::resort})
    migrate[phase_name(p)] = {{"total_seconds_max", bmax[int(p)]}, {"total_seconds_mean", bsum[int(p)] / P}};
  j["balance_migrate_phases"] = migrate;
  j["migration"] = {{"exchanges", ms.exchanges},
                    {"particles_sent", migsum[0]},
                    {"particles_received", migsum[1]},
                    {"messages", migsum[2]},
                    {"node_copies", migsum[3]},
                    {"node_handle_exchanges", ms.handle_exchanges},
                    {"node_window_exchanges", ms.window_exchanges},
                    {"exchanges_overlapped", ms.overlapped},
                    {"buffer_bytes_max", held_max[0]},
                    {"buffer_bytes_peak_max", held_max[1]},
                    {"gpu_aware_mpi", ms.gpu_aware},
                    {"node_copy", ms.node_copy},
                    {"overlap", ms.overlap}};
  j["load"] = {{"max", lmax},
               {"min", lmin},
               {"mean", double(lsum) / P},
               {"max_over_mean", lsum > 0 ? double(lmax) * P / double(lsum) : 0.0}};
  {
    const auto& h = e.load_history();
    long long balances = 0;
    double worst = 0, sum = 0;
    for (const auto& l : h) {
      balances += l.balanced;
      worst = std::max(worst, l.max_over_mean);
      sum += l.max_over_mean;
    }
    double spent = 0;  // the slowest rank's time in each balance phase, summed
    for (Phase p :
         {Phase::balance_histogram, Phase::balance_reduce, Phase::balance_search, Phase::balance_migrate})
      spent += maxv[int(p)];
    j["balance"] = {{"mode", to_string(s.balance.mode)},
                    {"histogram", to_string(s.balance.histogram)},
                    {"balances", balances},
                    {"seconds_per_balance", balances > 0 ? spent / double(balances) : 0.0},
                    {"max_over_mean_final", h.empty() ? 1.0 : h.back().max_over_mean},
                    {"max_over_mean_worst", worst},
                    {"max_over_mean_average", h.empty() ? 1.0 : sum / double(h.size())}};
  }
  const auto& r = e.resort();
  j["defrag"] = {{"mode", to_string(s.defrag)},
                 {"order", to_string(resolve_order(s.order, e.nranks()))},
                 {"resorts_rank0", r.sorts()},
                 {"resorts_all_ranks", sorts_sum},  {"interval_rank0", r.interval()},
                 {"fit_A_seconds", r.last_fit().A}, {"fit_B_seconds", r.last_fit().B},
                 {"tsort_seconds", r.last_tsort()}, {"s_opt", r.last_optimum()}};
  return j.dump(2) + "\n";
}

}  // namespace drift

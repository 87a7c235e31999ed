// drift: the command-line driver. It owns the schedule (setup, stepping,
// outputs); the physics and the communication live in drift::core.
#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <new>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "bench.hpp"
#include "drift/checkpoint.hpp"
#include "drift/detail/program.hpp"
#include "drift/detail/format.hpp"
#include "drift/engine.hpp"
#include "drift/error.hpp"
#include "drift/grid.hpp"
#include "drift/output.hpp"
#include "drift/run_directory.hpp"
#include "drift/scene.hpp"
#include "drift/snapshot.hpp"
#include "drift/version.hpp"
#include "chart.hpp"
#include "field_sample.hpp"
#include "movie.hpp"
#include "paraview.hpp"
#include "plan.hpp"
#include "progress.hpp"
#ifdef DRIFT_HAVE_VIZ
#include "drift/viz/charts.hpp"
#include "drift/viz/display.hpp"
#include "drift/viz/pvtu_writer.hpp"
#include "drift/viz/viewer.hpp"
#endif

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// What a rank that ran out of memory says: the rank and what the run needs of it.
std::string out_of_memory(int rank) {
  return "rank " + std::to_string(rank) +
         ": out of memory (std::bad_alloc): the host's memory or `ulimit -v` is too small for this rank's "
         "share (the particle store takes 28 bytes a particle in float64 and 20 in float32, then the "
         "exchange's buffers and the re-sort's scratch up to as much again: use more ranks or fewer particles)";
}

/// Runs `fn` on every rank; if any rank throws drift::Error, the lowest such rank
/// prints its message and every rank returns that rank's exit code (0 on success).
int collective(MPI_Comm comm, const std::function<void()>& fn) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  int code = 0;
  std::string msg;
  try {
    fn();
  } catch (const drift::Error& e) {
    code = e.exit_code();
    msg = e.what();
  } catch (const std::bad_alloc&) {
    code = 3;
    msg = out_of_memory(rank);
  } catch (const std::exception& e) {
    code = 3;
    msg = e.what();
  }
  int mine = code ? rank : size, first = size;
  MPI_Allreduce(&mine, &first, 1, MPI_INT, MPI_MIN, comm);
  if (first == size) return 0;
  if (rank == first) std::fprintf(stderr, "drift: error: %s\n", msg.c_str());
  MPI_Bcast(&code, 1, MPI_INT, first, comm);
  return code;
}

/// Reads the scene on rank 0 and broadcasts the text, so every rank parses the same bytes.
std::string read_scene_text(MPI_Comm comm, const std::string& path) {
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  std::string text, err;
  if (rank == 0) {
    try {
      text = drift::read_scene_file(path);
    } catch (const std::exception& e) {  // std::bad_alloc too: the other ranks wait for the broadcast
      err = std::string("cannot read scene file '") + path + "': " + e.what();
      if (const auto* de = dynamic_cast<const drift::Error*>(&e)) err = de->what();
    }
  }
  long long sizes[2] = {(long long)text.size(), (long long)err.size()};
  MPI_Bcast(sizes, 2, MPI_LONG_LONG, 0, comm);
  text.resize(size_t(sizes[0]));
  err.resize(size_t(sizes[1]));
  MPI_Bcast(text.data(), int(sizes[0]), MPI_CHAR, 0, comm);
  MPI_Bcast(err.data(), int(sizes[1]), MPI_CHAR, 0, comm);
  if (!err.empty()) throw drift::Error(err);
  return text;
}

#ifndef DRIFT_HAVE_VIZ
constexpr const char* kNoViewer =
    "this build of drift has no viewer (configure where VTK 9 is found: libvtk9-dev)";
#endif

/// A gridded field's grid and memory, on rank 0 at the start of a run.
void print_grid(const drift::Engine& e) {
  const auto* g = dynamic_cast<const drift::GridEngine*>(&e);
  if (!g || e.rank() != 0) return;
  const std::vector<double>& t = g->grid_times();
  const std::string frames = t.size() == 1 ? "steady" : std::to_string(t.size()) + " frames from t = " +
                                                            std::to_string(t.front()) + " to " + std::to_string(t.back());
  std::fprintf(stderr, "drift: field: grid %s, %s, %s per rank held%s\n", g->grid_geometry().describe().c_str(),
               frames.c_str(), drift::detail::format_mebibytes(g->grid_bytes()).c_str(),
               t.size() > 2 ? " (with the frames read ahead)" : "");
}

struct RunArgs {
  std::string scene_path;
  std::vector<std::string> sets;
  std::string out;
  std::string backend = "auto";
  std::string restart;  ///< a checkpoint file, or a directory of them
  bool overwrite = false;  ///< replace an earlier run's outputs in --out
};

/// The movie (viz.movie) and the balance chart (output.balance_chart) on rank 0 once the run
/// is written: a failure is a warning, since every output of the run is already there.
void end_of_run_pictures(const drift::Scene& scene, const std::string& out) {
  if (scene.viz_movie && scene.viz_every > 0) {
    if (drift::find_program("ffmpeg").empty()) {
      std::fprintf(stderr, "drift: warning: viz.movie: no ffmpeg on PATH (Debian: apt-get install ffmpeg); no movie\n");
    } else if (std::filesystem::is_directory(out + "/frames")) {
      try {
        drift::app::MovieArgs m;
        m.out = out;
        m.fps = scene.viz_fps;
        drift::app::make_movie(m);
      } catch (const drift::Error& e) {
        std::fprintf(stderr, "drift: warning: viz.movie: %s\n", e.what());
      }
    }
  }
#ifdef DRIFT_HAVE_VIZ
  if (scene.balance_chart) try {
      auto display = drift::viz::Display::ensure(1024, 640);
      drift::viz::chart_balance(out + "/balance.csv", out + "/balance.png");
    } catch (const std::exception& e) {
      std::fprintf(stderr, "drift: warning: output.balance_chart: %s\n", e.what());
    }
#else
  if (scene.balance_chart) std::fprintf(stderr, "drift: warning: output.balance_chart: %s\n", kNoViewer);
#endif
}

/// The start's line on compensation: what "auto" chose and why (float32, or a stall), or a
/// warning where an explicit "off" leaves a stall (drift/compensation.hpp).
void say_compensation(const drift::Scene& scene, const drift::Engine& e, bool restarted) {
  const drift::CompensationJudgement& j = e.compensation_judgement();
  const char* used = e.compensates() ? "kahan" : "off";
  // Plain float64, the common case, says nothing; float32 says what it chose.
  const bool worth_saying = scene.precision == drift::Precision::float32 || e.compensates();
  switch (scene.compensation) {
    case drift::Compensation::auto_:
      if (!worth_saying) break;
      if (restarted)
        std::fprintf(stderr, "drift: compensation: %s (auto: as the checkpoint ran)\n", used);
      else
        std::fprintf(stderr, "drift: compensation: %s (auto: %s)\n", used, j.reason.c_str());
      break;
    case drift::Compensation::off:
      if (j.stalls)
        std::fprintf(stderr,
                     "drift: warning: compensation = \"off\": %s, so every position update rounds away a "
                     "sizeable part of its step and the particles lag or stop; compensation = \"auto\" or "
                     "\"kahan\" keeps it\n",
                     j.reason.c_str());
      break;
    case drift::Compensation::kahan:
      break;
  }
}

/// The first step after `step` that is a multiple of `every` (every > 0).
std::int64_t next_multiple(std::int64_t step, std::int64_t every) {
  return (step / every + 1) * every;
}

int run(MPI_Comm comm, const RunArgs& a) {
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  drift::Scene scene;
  std::string out = a.out;
  std::unique_ptr<drift::Engine> engine;
  const auto setup_start = Clock::now();

  int code = collective(comm, [&] {
    scene = drift::parse_scene(read_scene_text(comm, a.scene_path), a.scene_path, a.sets);
    if (out.empty()) out = "out/" + scene.name;
    // A fresh run does not mix its outputs with an earlier run's (docs/OUTPUT.md).
    if (rank == 0 && a.restart.empty() && !a.overwrite) {
      const std::vector<std::string> found = drift::earlier_run_outputs(out);
      if (!found.empty()) throw drift::Error(drift::earlier_run_message(out, found));
    }
    if (!drift::hdf5_built() && (scene.h5_every > 0 || scene.checkpoint_every > 0 || !a.restart.empty()))
      throw drift::Error(std::string(!a.restart.empty()   ? "--restart"
                                     : scene.h5_every > 0 ? "output.h5_every"
                                                          : "checkpoint.every") +
                         " needs HDF5, but this build of drift has none (configure where parallel HDF5 "
                         "is found: Debian's libhdf5-openmpi-dev)");
#ifndef DRIFT_HAVE_VIZ
    // Without VTK, the pictures and ParaView's series go off with a warning, as frames
    // do where nothing can render, unless viz.required.
    if (scene.pvtu_every > 0 && scene.viz_required)
      throw drift::Error(std::string("output.pvtu_every needs VTK, but ") + kNoViewer + " (viz.required = true)");
    if (scene.viz_every > 0 && scene.viz_required)
      throw drift::Error(std::string(kNoViewer) + " (viz.required = true)");
    if (scene.pvtu_every > 0 && rank == 0)
      std::fprintf(stderr, "drift: warning: output.pvtu_every needs VTK, but %s; ParaView's series is off\n",
                   kNoViewer);
    scene.pvtu_every = 0;
#endif
  });
  if (code) return code;
  // Every output file resolved and checked before anything runs (output_path).
  std::string initial_csv, final_csv;
  code = collective(comm, [&] {
    if (!scene.initial_csv.empty())
      initial_csv = drift::output_path(out, "output.initial_csv", scene.initial_csv, scene.checkpoint_dir);
    if (!scene.final_csv.empty())
      final_csv = drift::output_path(out, "output.final_csv", scene.final_csv, scene.checkpoint_dir);
    if (!initial_csv.empty() && initial_csv == final_csv)
      throw drift::Error("output.initial_csv and output.final_csv name the same file '" + final_csv + "'");
  });
  if (code) return code;
  const std::string checkpoints = std::filesystem::path(scene.checkpoint_dir).is_absolute()
                                      ? scene.checkpoint_dir
                                      : out + "/" + scene.checkpoint_dir;
  // Everything that can reject the input runs before the output directory is made.
  const drift::BackendKind want = drift::parse_backend_kind(a.backend);
  code = collective(comm, [&] {
    if (a.restart.empty()) {
      engine = drift::make_engine(scene, want, comm);
      print_grid(*engine);
      return;
    }
    drift::Restart r = drift::read_checkpoint(a.restart, scene, comm);
    if (scene.steps < r.state.step)
      throw drift::Error("time.steps = " + std::to_string(scene.steps) + " is below the checkpoint's step " +
                         std::to_string(r.state.step) + " (" + r.path +
                         "): time.steps is the run's last step, so raise it to continue the run");
    if (rank == 0)
      std::fprintf(stderr, "drift: restarting from %s: step %lld, %llu particles (written by %d rank(s))\n",
                   r.path.c_str(), (long long)r.state.step, (unsigned long long)r.count, r.saved_ranks);
    engine = drift::make_engine(scene, want, comm, &r.state);
    print_grid(*engine);
  });
  if (code) return code;
#ifdef DRIFT_HAVE_VIZ
  // The viewer before any output: viz.required with no way to render writes nothing. (It
  // makes OUT/frames only once it can render.)
  std::unique_ptr<drift::viz::Viewer> viewer;
  if (scene.viz_every > 0) {
    code = collective(comm, [&] { viewer = std::make_unique<drift::viz::Viewer>(scene, out, comm); });
    if (code) return code;
  }
#endif
  code = collective(comm, [&] {
    if (rank == 0) {
      if (a.overwrite) drift::remove_earlier_run(out);
      if (scene.checkpoint_every > 0) drift::prepare_output_dir(checkpoints);
      drift::prepare_output_dir(out);
    }
  });
  if (code) return code;
  const std::int64_t first_step = engine->step();
  std::unique_ptr<drift::SnapshotSeries> snapshots;
  code = collective(comm, [&] {
    if (rank == 0) drift::write_file_atomic(out + "/config.toml", drift::to_toml(scene));
    if (!scene.initial_csv.empty() && a.restart.empty()) {
      auto p = engine->gather_particles(0);
      if (rank == 0) {
        std::filesystem::create_directories(std::filesystem::path(initial_csv).parent_path());
        drift::write_particles_csv(initial_csv, p);
      }
    }
    if (scene.h5_every > 0) {
      snapshots = std::make_unique<drift::SnapshotSeries>(comm, out, a.restart.empty() ? -1 : first_step);
      if (a.restart.empty()) snapshots->write(*engine);
    }
  });
  if (code) return code;
#ifdef DRIFT_HAVE_VIZ
  std::unique_ptr<drift::viz::PvtuSeries> pvtu;
  if (scene.pvtu_every > 0) {
    code = collective(comm, [&] {
      pvtu = std::make_unique<drift::viz::PvtuSeries>(comm, out, a.restart.empty() ? -1 : first_step);
      pvtu->write(*engine);
    });
    if (code) return code;
  }
  if (viewer && viewer->on()) {
    code = collective(comm, [&] { viewer->frame(*engine); });
    if (code) return code;
  }
#else
  if (scene.viz_every > 0 && rank == 0)
    std::fprintf(stderr, "drift: warning: %s; frames are off\n", kNoViewer);
#endif
  const double setup = seconds_since(setup_start);

  const double n = double(engine->global_count());
  if (rank == 0)
    std::fprintf(stderr, "drift: %s: %.0f particles, %lld steps, %s backend on %s, %d rank(s) as %d x %d\n",
                 scene.source.c_str(), n, (long long)scene.steps, engine->backend_name().c_str(),
                 engine->device_name().c_str(), engine->nranks(), engine->grid().px(), engine->grid().py());
  if (rank == 0) say_compensation(scene, *engine, !a.restart.empty());
  drift::app::Progress progress(scene.steps, n, rank == 0 ? scene.progress_seconds : 0.0, stderr, first_step);
  // Outputs that fail stop the run on every rank (collectively, with the writer's
  // message); the last complete checkpoint is kept.
  std::int64_t last_checkpoint = -1, last_snapshot = a.restart.empty() ? 0 : first_step;
  const auto write_outputs = [&](bool final) {
    const std::int64_t s = engine->step();
    if (snapshots && s != last_snapshot && (s % scene.h5_every == 0 || final)) {
      snapshots->write(*engine);
      last_snapshot = s;
    }
#ifdef DRIFT_HAVE_VIZ
    if (viewer && viewer->on() && (s % scene.viz_every == 0 || final)) viewer->frame(*engine);
    if (pvtu && (s % scene.pvtu_every == 0 || final)) pvtu->write(*engine);
#endif
    if (scene.checkpoint_every > 0 && s != last_checkpoint && s != first_step &&
        (s % scene.checkpoint_every == 0 || final)) {
      drift::write_checkpoint(*engine, checkpoints, scene.checkpoint_keep);
      last_checkpoint = s;
    }
  };
  const auto start = Clock::now();
  // Steps per engine call: a few at first, then what fits a progress period.
  std::int64_t chunk = (scene.progress_seconds > 0 ? 8 : 128) * std::int64_t(scene.exchange_every);
  try {
    while (engine->step() < scene.steps && code == 0) {
      // Up to the next output, and at most `chunk` steps: the progress line between calls.
      // (Within a call the engine fuses each exchange's steps into one launch and may
      // complete an exchange behind the next advance: migration.overlap.)
      const std::int64_t s = engine->step();
      std::int64_t next = std::min(scene.steps, next_multiple(s, chunk));
      if (scene.h5_every > 0) next = std::min(next, next_multiple(s, scene.h5_every));
      if (scene.viz_every > 0) next = std::min(next, next_multiple(s, scene.viz_every));
      if (scene.pvtu_every > 0) next = std::min(next, next_multiple(s, scene.pvtu_every));
      if (scene.checkpoint_every > 0) next = std::min(next, next_multiple(s, scene.checkpoint_every));
      const auto advance_start = Clock::now();
      engine->advance(next - s);
      // The next call's length: about half a progress period (timed on the slowest rank,
      // so that every rank takes the same), so that a line comes within 1.5 periods; at
      // most 128 exchanges.
      if (scene.progress_seconds > 0) {
        double took = seconds_since(advance_start);
        MPI_Allreduce(MPI_IN_PLACE, &took, 1, MPI_DOUBLE, MPI_MAX, comm);
        const double fit = 0.5 * scene.progress_seconds * double(next - s) / std::max(took, 1e-9);
        const std::int64_t every = scene.exchange_every;
        chunk = std::clamp<std::int64_t>(std::int64_t(std::min(fit, 1e12)) / every, 1, 128) * every;
      }
      progress.update(engine->step(), engine->time(), drift::particle_steps(engine->load_history(), first_step));
      const bool final = engine->step() == scene.steps;
      if (scene.h5_every > 0 || scene.checkpoint_every > 0 || scene.viz_every > 0 || scene.pvtu_every > 0)
        code = collective(comm, [&] {
          try {
            write_outputs(final);
          } catch (const drift::FatalError& e) {
            // Every rank has it; parallel HDF5 cannot shut down after it: stop the job.
            progress.finish();
            if (rank == 0) {
              std::fprintf(stderr, "drift: error: %s\n", e.what());
              std::fflush(stderr);
              MPI_Abort(comm, e.exit_code());
            }
            MPI_Barrier(comm);
          }
        });
    }
  } catch (const std::bad_alloc&) {
    progress.finish();
    std::fprintf(stderr, "drift: error: %s\n", out_of_memory(rank).c_str());
    MPI_Abort(comm, 3);
  } catch (const std::exception& e) {
    // One rank failing mid-run cannot be recovered collectively: stop the whole job.
    progress.finish();
    std::fprintf(stderr, "drift: error: rank %d: %s\n", rank, e.what());
    const auto* de = dynamic_cast<const drift::Error*>(&e);
    MPI_Abort(comm, de ? de->exit_code() : 3);
  }
  MPI_Barrier(comm);
  const double wall = seconds_since(start);
  progress.finish();
  if (code) return code;

  std::string paraview_script;
  return collective(comm, [&] {
    if (!scene.final_csv.empty()) {
      auto p = engine->gather_particles(0);
      if (rank == 0) {
        std::filesystem::create_directories(std::filesystem::path(final_csv).parent_path());
        drift::write_particles_csv(final_csv, p);
      }
    }
    const std::string summary = drift::summary_json(*engine, wall, setup, first_step);
    if (rank == 0) {
      drift::write_load_csv(out + "/balance.csv", engine->load_history());
      drift::write_file_atomic(out + "/summary.json", summary);
      if (scene.pvtu_every > 0 || scene.h5_every > 0) paraview_script = drift::app::write_paraview_script(out);
      end_of_run_pictures(scene, out);
      const double work = drift::particle_steps(engine->load_history(), first_step);
      std::fprintf(stderr, "drift: done: %lld steps in %.3f s (%.3g particle-steps/s), t = %.6g; wrote %s/\n",
                   (long long)(engine->step() - first_step), wall, wall > 0 ? work / wall : 0.0, engine->time(),
                   out.c_str());
      // Where to look.
      if (scene.viz_every > 0 && std::filesystem::is_directory(out + "/frames")) {
        if (std::filesystem::exists(out + "/movie.mp4"))
          std::fprintf(stderr, "drift:   frames: %s/frames/, movie: %s/movie.mp4\n", out.c_str(), out.c_str());
        else
          std::fprintf(stderr, "drift:   frames: %s/frames/ (a movie: drift movie %s)\n", out.c_str(), out.c_str());
      }
      if (std::filesystem::exists(out + "/balance.png") && scene.balance_chart)
        std::fprintf(stderr, "drift:   balance chart: %s/balance.png\n", out.c_str());
      if (!paraview_script.empty())
        std::fprintf(stderr, "drift:   ParaView: paraview --script=%s\n", paraview_script.c_str());
    }
  });
}

int info(MPI_Comm comm, bool keys) {
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  if (rank != 0) return 0;
  if (keys) {
    std::printf("%s", drift::describe_keys().c_str());
    return 0;
  }
  char lib[MPI_MAX_LIBRARY_VERSION_STRING];
  int len = 0;
  MPI_Get_library_version(lib, &len);
  std::string mpi(lib, size_t(len));
  if (auto nl = mpi.find('\n'); nl != std::string::npos) mpi.resize(nl);
  const int ndev = drift::cuda_device_count();
  std::printf("drift %s\n", DRIFT_VERSION);
  std::printf("backends built: omp%s\n", drift::cuda_backend_built() ? ", cuda" : "");
#ifdef DRIFT_HAVE_VIZ
  std::printf("viewer (VTK frames, ParaView output, charts): yes\n");
#else
  std::printf("viewer (VTK frames, ParaView output, charts): no (configure where VTK 9 is found)\n");
#endif
  std::printf("HDF5 checkpoints and snapshots: %s\n",
              drift::hdf5_built() ? ("yes (parallel HDF5 " + drift::hdf5_version() + ")").c_str() : "no");
  std::printf("CUDA devices visible: %d\n", ndev);
  for (int i = 0; i < ndev; ++i) std::printf("  [%d] %s\n", i, drift::cuda_device_name(i).c_str());
  std::printf("default backend here: %s\n",
              drift::to_string(drift::resolve_backend(drift::BackendKind::automatic)));
  std::printf("MPI library: %s\n", mpi.c_str());
  return 0;
}

/// --backend, as every subcommand that runs kernels takes it.
void add_backend_option(CLI::App* cmd, std::string& backend) {
  cmd->add_option("--backend", backend, "auto (cuda when a GPU is visible), cuda or omp")
      ->check(CLI::IsMember({"auto", "cuda", "omp"}));
}

/// Takes a count written as a float when it is a whole number (1e6, as scenes take it).
CLI::Validator whole_number() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        char* end = nullptr;
        const double d = std::strtod(s.c_str(), &end);
        if (end == s.c_str() || *end != '\0' || s.find_first_of(".eE") == std::string::npos) return "";
        if (!(d >= 0 && d <= 9.007199254740992e15) || d != std::floor(d)) return "'" + s + "' is not a whole number";
        s = std::to_string(static_cast<unsigned long long>(d));
        return "";
      },
      "", "whole number");
}

/// --precision for the benchmarks: a comma-separated list.
void add_precisions_option(CLI::App* cmd, std::vector<std::string>& precisions) {
  cmd->add_option("--precision", precisions,
                  "float64, float32 and/or float32+fast (the GPU's fast trigonometry; comma separated)")
      ->check(CLI::IsMember({"float64", "float32", "float32+fast"}))
      ->delimiter(',');
}

/// For a command line whose (sub)command is not one drift has: "unknown command 'x' (the
/// commands: ...)"; empty otherwise.
std::string unknown_command(CLI::App& app) {
  CLI::App* at = &app;
  std::string path = "drift";
  for (std::vector<CLI::App*> chosen; !(chosen = at->get_subcommands()).empty();) {
    at = chosen.front();
    path += " " + at->get_name();
  }
  const std::vector<CLI::App*> all = at->get_subcommands([](CLI::App*) { return true; });
  const std::vector<std::string> rest = at->remaining();
  if (all.empty() || (!rest.empty() && rest.front().rfind("-", 0) == 0)) return "";
  std::string names;
  for (const CLI::App* c : all) names += (names.empty() ? "" : ", ") + c->get_name();
  if (rest.empty()) return path + " needs a command: " + names;
  return "unknown command '" + rest.front() + "' (the commands of " + path + ": " + names + ")";
}

}  // namespace

int main(int argc, char** argv) {
  // A write past `ulimit -f` fails with EFBIG (an exit code 3 naming the file, no .tmp
  // left) instead of killing the rank with SIGXFSZ.
  std::signal(SIGXFSZ, SIG_IGN);
  MPI_Init(&argc, &argv);
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);

  CLI::App app{"drift: passive tracer particles in 2D velocity fields on GPU clusters"};
  app.set_version_flag("--version", std::string("drift ") + DRIFT_VERSION);
  app.require_subcommand(1);
  // --help shows each option's default (subcommands take this from the app when made).
  app.option_defaults()->always_capture_default();
  RunArgs ra;
  auto* run_cmd = app.add_subcommand("run", "run a scene (directly as one rank, or under mpirun)");
  run_cmd->add_option("scene", ra.scene_path, "scene file (TOML)")->required();
  run_cmd->add_option("--set", ra.sets, "override a scene key: --set key=value (repeatable)");
  run_cmd->add_option("--out", ra.out, "output directory (default: out/<scene name>)");
  add_backend_option(run_cmd, ra.backend);
  run_cmd->add_option("--restart", ra.restart,
                      "continue from a checkpoint file, or from the newest complete one in a directory");
  run_cmd
      ->add_flag("--overwrite", ra.overwrite,
                 "replace an earlier run's outputs in --out (only drift's own files are removed)")
      ->excludes("--restart");
  bool keys = false;
  auto* info_cmd = app.add_subcommand("info", "version, backends built, GPUs seen, MPI library");
  info_cmd->add_flag("--keys", keys, "list every scene key with its default");

  drift::app::PlanArgs pa;
  auto* plan_cmd = app.add_subcommand(
      "plan", "the cheapest integrator, dt and precision meeting the scene's accuracy.tolerance");
  plan_cmd->add_option("scene", pa.scene_path, "scene file (TOML)")->required();
  plan_cmd->add_option("--set", pa.sets, "override a scene key: --set key=value (repeatable)");
  plan_cmd->add_option("--pilot-particles", pa.pilot_particles, "particles of each pilot run")
      ->transform(whole_number())
      ->check(CLI::Range(1, 100000000));
  plan_cmd->add_option("--dt-min", pa.dt_min, "the finest dt to try (default: no bound but the pilots' time)")
      ->check(CLI::PositiveNumber);
  plan_cmd->add_option("--dt-max", pa.dt_max, "the coarsest dt to try (default: the whole span in one step)")
      ->check(CLI::PositiveNumber);
  add_backend_option(plan_cmd, pa.backend);
  plan_cmd->add_option("--write", pa.write, "write the scene with the recommendation applied to this file");
  plan_cmd->add_option("--json", pa.json, "write every candidate and the recommendation to this JSON file");
  drift::app::HistogramBenchArgs hb;
  auto* bench_cmd = app.add_subcommand("bench", "micro-benchmarks of the library's kernels (rank 0)");
  bench_cmd->require_subcommand(1);
  auto* hist_cmd = bench_cmd->add_subcommand(
      "histogram", "per-cell counts with every method: privatized, atomic, reduction (paper Fig. 16)");
  hist_cmd->add_option("--particles", hb.particles, "particles counted")
      ->transform(whole_number())
      ->check(CLI::PositiveNumber);
  hist_cmd->add_option("--cells", hb.cells, "cell counts to try (repeatable)")
      ->check(CLI::Range(1, 1 << 20))
      ->delimiter(',');
  hist_cmd->add_option("--reps", hb.reps, "timed repetitions per method (the best is kept)")
      ->check(CLI::Range(1, 100000));
  add_backend_option(hist_cmd, hb.backend);
  hist_cmd->add_option("--json", hb.json, "also write the results as JSON to this file");
  drift::app::AccuracyBenchArgs ab;
  auto* acc_cmd = bench_cmd->add_subcommand(
      "accuracy",
      "error against wall time per particle-step for every integrator, dt and precision (on every rank of "
      "mpirun)");
  acc_cmd
      ->add_option("--scenes", ab.scenes,
                   "vortex, rotation, uniform, jumps (uniform and fast: particles cross several "
                   "subdomains a step under mpirun) (comma separated)")
      ->check(CLI::IsMember({"vortex", "rotation", "uniform", "jumps"}))
      ->delimiter(',');
  acc_cmd->add_option("--integrators", ab.integrators, "integrators (comma separated)")->delimiter(',');
  acc_cmd
      ->add_option(
          "--precision", ab.precisions,
          "float64, float32, float32+fast (the GPU's fast trigonometry), float32+kahan (comma separated)")
      ->check(CLI::IsMember({"float64", "float32", "float32+fast", "float32+kahan"}))
      ->delimiter(',');
  acc_cmd->add_option("--steps", ab.steps, "step counts over each scene's time span (comma separated)")
      ->check(CLI::Range(1, 100000000))
      ->delimiter(',');
  acc_cmd->add_option("--particles", ab.particles, "particles per run")
      ->transform(whole_number())
      ->check(CLI::Range(1, 1000000000));
  acc_cmd
      ->add_option("--periods", ab.periods,
                   "run each case over this many times the scene's span, with the same dt (comma separated)")
      ->check(CLI::Range(1, 1000))
      ->delimiter(',');
  add_backend_option(acc_cmd, ab.backend);
  acc_cmd->add_option("--csv", ab.csv, "also write the rows as CSV to this file");
  drift::app::StepBenchArgs sb;
  auto* step_cmd = bench_cmd->add_subcommand(
      "step",
      "the RK4 step (vortex by default) by phase for several sizes, against the measured copy bandwidth");
  step_cmd->add_option("--particles", sb.particles, "particle counts (comma separated)")
      ->check(CLI::Range(1.0, 1e10))
      ->delimiter(',');
  add_precisions_option(step_cmd, sb.precisions);
  step_cmd->add_option("--steps", sb.steps, "timed steps per case")->check(CLI::Range(1, 1000000));
  step_cmd->add_option("--fused", sb.fused, "steps per launch (migration.exchange_every)")
      ->check(CLI::Range(1, 1000000));
  step_cmd
      ->add_option("--field", sb.field,
                   "the velocity field (vortex: trigonometry; rotation, uniform: none; user-vortex, "
                   "user-rotation: the same through the user-field door, drift/user_field.hpp; grid: the vortex "
                   "on a steady grid, grid-series: two frames in memory, grid-files: a frame on disk every 10 steps)")
      ->check(CLI::IsMember({"vortex", "rotation", "uniform", "user-vortex", "user-rotation", "grid", "grid-series",
                             "grid-files"}));
  step_cmd->add_option("--order", sb.order, "memory.order of the particles: slots (as created) or cells")
      ->check(CLI::IsMember({"slots", "cells"}));
  step_cmd->add_option("--grid", sb.grid, "grid fields: nodes a side (default 1024)")->check(CLI::Range(4, 1 << 16));
  step_cmd->add_option("--interpolation", sb.interpolation, "grid fields: linear or cubic")
      ->check(CLI::IsMember({"linear", "cubic"}));
  step_cmd->add_option("--dt", sb.dt, "the time step (the vortex's near stages run for dt <= 1/64)")
      ->check(CLI::PositiveNumber);
  add_backend_option(step_cmd, sb.backend);
  step_cmd->add_option("--json", sb.json, "also write the results as JSON to this file");

  drift::app::MovieArgs ma;
  drift::app::FieldSampleArgs fa;
  auto* field_cmd = app.add_subcommand("field", "velocity fields as data");
  auto* sample_cmd = field_cmd->add_subcommand(
      "sample", "a scene's field sampled on a grid over its domain, as .vti or .vtkhdf (or a .pvd series of them)");
  field_cmd->require_subcommand(1);
  sample_cmd->add_option("scene", fa.scene_path, "scene file (TOML)")->required();
  sample_cmd->add_option("--set", fa.sets, "override a scene key: --set key=value (repeatable)");
  sample_cmd->add_option("--nx", fa.nx, "nodes on x, from domain.lo to domain.hi")->required();
  sample_cmd->add_option("--ny", fa.ny, "nodes on y")->required();
  sample_cmd->add_option("--frames", fa.frames, "frames, at time.t0, t0 + every, ... (default 1)");
  sample_cmd->add_option("--every", fa.every, "time between frames");
  sample_cmd->add_option("--out", fa.out, "the .vti or .vtkhdf (one frame) or .pvd (a series) to write")->required();
  sample_cmd->add_option("--format", fa.format, "the frames of a .pvd series: vti or vtkhdf (HDF5)")
      ->check(CLI::IsMember({"vti", "vtkhdf"}))
      ->capture_default_str();
  auto* movie_cmd = app.add_subcommand("movie", "the frames of a run (OUT/frames) as a movie (ffmpeg)");
  movie_cmd->add_option("out", ma.out, "the run's output directory")->required();
  movie_cmd->add_option("--fps", ma.fps, "frames per second")->check(CLI::Range(1, 240));
  movie_cmd->add_option("--output", ma.file, "the movie to write: .mp4, .mov, .mkv, .webm or .gif (default OUT/movie.mp4)");
  drift::app::ParaviewArgs pva;
  auto* paraview_cmd = app.add_subcommand(
      "paraview", "write OUT/open_in_paraview.py: the run's particles, subdomains and field in ParaView, over time");
  paraview_cmd->add_option("out", pva.out, "the run's output directory")->required();
  drift::app::ChartArgs ca;
  auto* chart_cmd = app.add_subcommand("chart", "charts (PNG) drawn with VTK from the CSVs drift writes");
  chart_cmd->require_subcommand(1);
  auto* chart_balance =
      chart_cmd->add_subcommand("balance", "max/min and max/mean load over the steps of a run");
  chart_balance->add_option("input", ca.input, "a run's output directory or its balance.csv")->required();
  chart_balance->add_option("--png", ca.png, "the PNG to write (default: beside the CSV)");
  auto* chart_acc =
      chart_cmd->add_subcommand("accuracy", "error against cost (or dt) from drift bench accuracy --csv");
  chart_acc->add_option("input", ca.input, "the CSV")->required();
  chart_acc->add_option("--scene", ca.scene, "vortex, rotation or uniform")
      ->check(CLI::IsMember({"vortex", "rotation", "uniform"}));
  chart_acc->add_option("--against", ca.against, "cost (wall time per particle-step) or dt")
      ->check(CLI::IsMember({"cost", "dt"}));
  chart_acc->add_option("--plans", ca.plans, "drift plan --json files whose picks to mark (comma separated)")
      ->delimiter(',');
  chart_acc->add_option("--png", ca.png, "the PNG to write (default: beside the CSV)");
  auto* chart_hist = chart_cmd->add_subcommand(
      "histogram", "time of each counting method against cells (bench histogram --json)");
  chart_hist->add_option("input", ca.input, "the JSON")->required();
  chart_hist->add_option("--png", ca.png, "the PNG to write (default: beside the JSON)");
  auto* chart_step =
      chart_cmd->add_subcommand("step", "advance particle-steps/s against N (bench step --json)");
  chart_step->add_option("input", ca.input, "the JSON")->required();
  chart_step->add_option("--baseline", ca.baseline, "a reference kernel's particle-steps/s, drawn flat");
  chart_step->add_option("--png", ca.png, "the PNG to write (default: beside the JSON)");
  auto* chart_csv =
      chart_cmd->add_subcommand("csv", "columns of any CSV against one column, a line per group");
  chart_csv->add_option("input", ca.input, "the CSV")->required();
  chart_csv->add_option("--x", ca.csv.x, "the x column (a text column becomes categories)")->required();
  chart_csv->add_option("--y", ca.csv.y, "the y column(s) (comma separated)")->required()->delimiter(',');
  chart_csv->add_option("--group", ca.csv.group, "columns whose values make one line each (comma separated)")
      ->delimiter(',');
  chart_csv->add_option("--where", ca.csv.where,
                        "keep rows with COLUMN=VALUE or COLUMN=A|B (repeatable: all must hold)");
  chart_csv->add_option("--rename", ca.csv.rename, "OLD=NEW: a line's name in the legend (repeatable)");
  chart_csv->add_flag("--log-x", ca.csv.log_x, "logarithmic x axis");
  chart_csv->add_flag("--log-y", ca.csv.log_y, "logarithmic y axis");
  chart_csv->add_option("--title", ca.csv.title, "the chart's title (default: the file name)");
  chart_csv->add_option("--x-label", ca.csv.x_label, "the x axis title (default: the column)");
  chart_csv->add_option("--y-label", ca.csv.y_label, "the y axis title (default: the column)");
  chart_csv->add_option("--png", ca.png, "the PNG to write (default: beside the CSV)");

  drift::app::FrameBenchArgs fb;
  auto* frame_cmd = bench_cmd->add_subcommand(
      "frame", "what a frame costs before rendering: binning into its pixels on the device and the reduce");
  frame_cmd->add_option("--particles", fb.particles, "particle counts (comma separated)")
      ->check(CLI::Range(1.0, 1e10))
      ->delimiter(',');
  frame_cmd->add_option("--width", fb.width, "frame width")->check(CLI::Range(64, 8192));
  frame_cmd->add_option("--height", fb.height, "frame height")->check(CLI::Range(64, 8192));
  frame_cmd->add_option("--reps", fb.reps, "timed repetitions (the best is kept)")
      ->check(CLI::Range(1, 10000));
  add_backend_option(frame_cmd, fb.backend);
  frame_cmd->add_option("--json", fb.json, "also write the results as JSON to this file");

  drift::app::CommBenchArgs cb;
  auto* comm_cmd = bench_cmd->add_subcommand(
      "comm", "MPI ping-pong latency and bandwidth between ranks 0 and 1 (np >= 2)");
  comm_cmd->add_option("--bytes", cb.bytes, "message sizes (comma separated)")
      ->check(CLI::Range(0.0, 2e9))
      ->delimiter(',');
  comm_cmd->add_option("--reps", cb.reps, "timed round trips per size (the best is kept)")
      ->check(CLI::Range(1, 100000));
  comm_cmd->add_option("--json", cb.json, "also write the results as JSON to this file");

  int code = 0;
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    code = rank == 0 ? app.exit(e) : 0;
    MPI_Finalize();
    return code;
  } catch (const CLI::CallForVersion& e) {
    code = rank == 0 ? app.exit(e) : 0;
    MPI_Finalize();
    return code;
  } catch (const CLI::ParseError& e) {
    const std::string unknown = unknown_command(app);
    if (rank == 0)
      std::fprintf(stderr, "drift: error: %s\nRun 'drift --help' for usage.\n",
                   unknown.empty() ? e.what() : unknown.c_str());
    MPI_Finalize();
    return 2;
  }
  if (*run_cmd)
    code = run(MPI_COMM_WORLD, ra);
  else if (*info_cmd)
    code = info(MPI_COMM_WORLD, keys);
  else if (*movie_cmd)
    code = rank == 0 ? drift::app::movie(ma) : 0;
  else if (*paraview_cmd)
    code = rank == 0 ? drift::app::paraview(pva) : 0;
  else if (*sample_cmd)
    code = drift::app::field_sample(MPI_COMM_WORLD, fa);
  else if (*chart_balance || *chart_acc || *chart_hist || *chart_step || *chart_csv) {
    ca.kind = *chart_balance ? "balance"
              : *chart_hist  ? "histogram"
              : *chart_step  ? "step"
              : *chart_csv   ? "csv"
                             : "accuracy";
    code = drift::app::chart(MPI_COMM_WORLD, ca);
  } else if (*plan_cmd)
    code = drift::app::plan(MPI_COMM_WORLD, pa);
  else if (*acc_cmd)
    code = drift::app::bench_accuracy(MPI_COMM_WORLD, ab);
  else if (*step_cmd)
    code = drift::app::bench_step(MPI_COMM_WORLD, sb);
  else if (*comm_cmd)
    code = drift::app::bench_comm(MPI_COMM_WORLD, cb);
  else if (*frame_cmd)
    code = drift::app::bench_frame(MPI_COMM_WORLD, fb);
  else if (*hist_cmd)
    code = drift::app::bench_histogram(MPI_COMM_WORLD, hb);
  MPI_Finalize();
  return code;
}

#include "commands/bench/study_bench.h"

#include "io/safe_output.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>

#include "commands/study/study.h"

namespace sadfor::app {

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

StudyBenchReport run_study_bench(const std::vector<std::string>& files, int threads, int repeats) {
  StudyBenchReport rep;
  rep.studies = files;
  rep.threads = threads;
  rep.repeats = repeats;
  std::vector<StudyPlan> plans;
  for (const std::string& f : files) {
    plans.push_back(load_study_plan(f));
    rep.evaluations += plans.back().evaluations.size();
  }
  // A private directory from mkdtemp: a predictable name in /tmp could be planted as a link by
  // another user. It is removed at the end and on a fatal signal.
  const StagingDirectory scratch(std::filesystem::temp_directory_path().string());
  const std::filesystem::path tmp = scratch.path();
  std::vector<double> t1, tn;
  std::vector<std::string> csv1, csvn;
  for (int r = 0; r < repeats; ++r) {
    for (int th : {1, threads}) {
      std::vector<std::string> csv;
      const auto t0 = std::chrono::steady_clock::now();
      for (const StudyPlan& p : plans) {
        LoggedRunOptions o;
        o.threads = th;
        o.progress = false;
        const StudyRun run = evaluate_study(p, (tmp / p.name).string(), o);
        csv.push_back(evaluations_csv(p, run.results));
      }
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      (th == 1 ? t1 : tn).push_back(s);
      (th == 1 ? csv1 : csvn) = csv;
    }
  }
  rep.seconds_1 = median(t1);
  rep.seconds_n = median(tn);
  rep.speedup = rep.seconds_1 / rep.seconds_n;
  rep.identical = csv1 == csvn;
  return rep;
}

nlohmann::json study_bench_to_json(const StudyBenchReport& r) {
  return {{"studies", r.studies},       {"evaluations", r.evaluations}, {"threads", r.threads},
          {"repeats", r.repeats},       {"seconds_1_thread", r.seconds_1}, {"seconds_n_threads", r.seconds_n},
          {"speedup", r.speedup},       {"identical", r.identical}};
}

std::string study_bench_to_text(const StudyBenchReport& r) {
  char buf[512];
  std::string names;
  for (const std::string& s : r.studies) names += (names.empty() ? "" : ", ") + s;
  std::snprintf(buf, sizeof buf,
                "studies: %s (%zu evaluations)\n1 thread: %.2f s (%.1f evaluations/s)\n%d threads: %.2f s (%.1f evaluations/s)\n"
                "speedup: %.2f (median of %d interleaved runs each)\nidentical evaluations.csv: %s\n",
                names.c_str(), r.evaluations, r.seconds_1, r.evaluations / r.seconds_1, r.threads, r.seconds_n,
                r.evaluations / r.seconds_n, r.speedup, r.repeats, r.identical ? "yes" : "NO");
  return buf;
}

}  // namespace sadfor::app

#include "commands/common/output_claim.h"

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string_view>

#include <nlohmann/json.hpp>

#include "io/config_json.h"
#include "io/text_format.h"

namespace sadfor::app {

namespace {

/// "--out: value DIR: ", the head of every refusal of the output directory.
std::string out_where(const std::string& out_dir) { return "--out: value " + value_text(nlohmann::json(out_dir), 1000) + ": "; }

/// The size of a file and its FNV-1a 64 as 16 hex digits, read in pieces: a check that the set is
/// the one the manifest lists (an interrupted or mixed set), not a defence against a forger.
struct Digest {
  std::uint64_t bytes = 0;
  std::string fnv1a64;
};

Digest digest_of(const std::string& path) {
  std::uint64_t h = 0xcbf29ce484222325ULL, size = 0;
  read_output_file_chunks(path, [&](std::string_view bytes) {
    size += bytes.size();
    for (const unsigned char c : bytes) {
      h ^= c;
      h *= 0x100000001b3ULL;
    }
  });
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return {size, hex};
}

/// A name the manifest may list: relative, inside the directory, no "..".
bool inside(const std::string& name) {
  const std::filesystem::path p(name);
  if (name.empty() || p.is_absolute()) return false;
  return std::none_of(p.begin(), p.end(), [](const std::filesystem::path& part) { return part == ".."; });
}

/// Whether out_dir/name holds exactly the bytes a manifest entry lists (its size and checksum).
bool matches_entry(const std::string& out_dir, const std::string& name, const nlohmann::json& entry) {
  try {
    const Digest d = digest_of(path_in(out_dir, name));
    return entry.at("bytes").get<std::uint64_t>() == d.bytes && entry.at("fnv1a64").get<std::string>() == d.fnv1a64;
  } catch (const std::exception&) {
    return false;
  }
}

/// The files of the old set in out_dir: the names its manifest lists whose content is still the one
/// listed ({} without a readable manifest). A file that does not match (a manifest copied from
/// elsewhere or edited to list a user's files) is no member of the set, and --restart leaves it.
std::vector<std::string> manifest_names(const std::string& out_dir) {
  std::vector<std::string> names;
  try {
    const nlohmann::json m = nlohmann::json::parse(read_output_file(path_in(out_dir, kManifestFile)));
    for (const nlohmann::json& f : m.at("files")) {
      if (!f.at("name").is_string()) continue;
      const std::string name = f.at("name").get<std::string>();
      if (inside(name) && matches_entry(out_dir, name, f)) names.push_back(name);
    }
  } catch (const std::exception&) {
  }
  return names;
}

/// Throws unless no output of the claim, and no file in a subdirectory of out_dir, is its input.
void refuse_input_as_output(const std::string& out_dir, const OutputClaim& claim) {
  if (claim.input.empty()) return;
  const auto refuse = [&](const std::string& name) {
    throw InputError(out_where(out_dir) + name + " is the input file " + value_text(nlohmann::json(claim.input), 1000) +
                     "; an output may not overwrite the input of its run");
  };
  std::vector<std::string> names = claim.files;
  names.insert(names.end(), {kOwnerFile, kManifestFile});
  for (const std::string& f : names)
    if (is_same_file(claim.input, path_in(out_dir, f))) refuse(f);
  // The subdirectories (tolerance_check/, verification/) hold outputs as well.
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(out_dir, ec)) {
    if (!e.is_directory(ec) || e.is_symlink(ec)) continue;
    for (const auto& f : std::filesystem::directory_iterator(e.path(), ec))
      if (f.is_regular_file(ec) && is_same_file(claim.input, f.path().string()))
        refuse((e.path().filename() / f.path().filename()).string());
  }
}

/// The directory's owner and the set's state after a successful claim: the manifest goes (the set is
/// not whole until the run writes it again), with restart every member of the old set as well, and
/// the owner file names this run before its first record.
void take_directory(const std::string& out_dir, const OutputClaim& claim, bool restart) {
  const std::vector<std::string> listed = restart ? manifest_names(out_dir) : std::vector<std::string>{};
  try {
    remove_output_file(path_in(out_dir, kManifestFile));
    if (restart) {
      // A listed file whose directory is gone or is a link now is no member to remove.
      for (const std::string& f : listed) {
        try {
          if (f != "evaluations.log") remove_output_file(path_in(out_dir, f));
        } catch (const OutputError&) {
        }
      }
      for (const std::string& f : claim.files)
        if (f != "evaluations.log") remove_output_file(path_in(out_dir, f));
    }
    write_file_atomically(path_in(out_dir, kOwnerFile),
                          nlohmann::json{{"kind", claim.kind}, {"name", claim.name}}.dump(2) + "\n");
  } catch (const OutputError& e) {
    throw InputError(out_where(out_dir) + e.what());
  }
}

}  // namespace

std::string previous_owner(const std::string& dir, std::string& kind) {
  const std::pair<const char*, const char*> markers[] = {
      {kOwnerFile, ""}, {"study.resolved.json", "study"}, {"best.json", "optimization"}, {"pareto.json", "Pareto study"},
      {"summary.json", "uq study"}};
  for (const auto& [file, what] : markers) {
    const std::string p = path_in(dir, file);
    std::error_code ec;
    if (!std::filesystem::exists(std::filesystem::symlink_status(p, ec))) continue;
    kind = what;
    try {
      const nlohmann::json j = read_input_file(p);
      const nlohmann::json* name = nullptr;
      if (std::string(file) == kOwnerFile) {
        if (j.contains("kind") && j.at("kind").is_string()) kind = j.at("kind").get<std::string>();
        if (j.contains("name") && !kind.empty()) name = &j.at("name");
      }
      if (j.contains("study") && j.at("study").contains("name")) name = &j.at("study").at("name");
      if (j.contains("input") && j.at("input").contains("optimize") && j.at("input").at("optimize").contains("name"))
        name = &j.at("input").at("optimize").at("name");
      if (j.contains("name") && j.at("name").is_string() && std::string(file) == "summary.json") name = &j.at("name");
      if (name != nullptr && name->is_string()) return name->get<std::string>();
    } catch (const InputError&) {
    }
    if (kind.empty()) kind = "unknown run";
    return "(unreadable " + std::string(file) + ")";
  }
  return "";
}

void claim_output_directory(const std::string& out_dir, const OutputClaim& claim) {
  const std::string where = out_where(out_dir);
  std::string previous_kind;
  const std::string previous = previous_owner(out_dir, previous_kind);
  if (!previous.empty() && (previous != claim.name || previous_kind != claim.kind))
    throw InputError(where + "holds the outputs of the " + previous_kind + " " + nlohmann::json(previous).dump() + "; the " +
                     claim.kind + " " + nlohmann::json(claim.name).dump() + " needs a directory of its own");
  try {
    for (const std::string& f : claim.files) check_output_target(path_in(out_dir, f));
    for (const char* f : {kOwnerFile, kManifestFile}) check_output_target(path_in(out_dir, f));
  } catch (const OutputError& e) {
    throw InputError(where + e.what());
  }
  refuse_input_as_output(out_dir, claim);
}

void write_output_manifest(const std::string& out_dir, const OutputClaim& claim) {
  nlohmann::json files = nlohmann::json::array();
  std::vector<std::string> names = committed_outputs(out_dir);
  std::sort(names.begin(), names.end());
  for (const std::string& name : names) {
    if (name == "evaluations.log" || name == kOwnerFile || name == kManifestFile) continue;
    if (name.size() > 16 && name.compare(name.size() - 16, 16, "/evaluations.log") == 0) continue;
    Digest d;
    try {
      d = digest_of(path_in(out_dir, name));
    } catch (const OutputError&) {
      continue;  // written, then removed by the run itself (a figure it no longer draws)
    }
    files.push_back({{"name", name}, {"bytes", d.bytes}, {"fnv1a64", d.fnv1a64}});
  }
  const nlohmann::json m = {{"kind", claim.kind}, {"name", claim.name}, {"files", files}};
  write_file_atomically(path_in(out_dir, kManifestFile), m.dump(2) + "\n");
}

void remove_interrupted_outputs(const std::string& out_dir, const OutputClaim& claim) {
  std::vector<std::string> names = committed_outputs(out_dir);
  names.insert(names.end(), claim.files.begin(), claim.files.end());
  for (const std::string& name : names) {
    const bool log = name == "evaluations.log" || (name.size() > 16 && name.compare(name.size() - 16, 16, "/evaluations.log") == 0);
    if (!log && name != kOwnerFile) remove_output_file(path_in(out_dir, name));
  }
}

void refuse_resume_with_restart(bool resume, bool restart) {
  if (resume && restart) throw InputError("--restart: value true: give --resume or --restart, not both");
}

void refuse_to_truncate_log(const std::string& out_dir, bool resume, bool restart) {
  const std::string path = path_in(out_dir, "evaluations.log");
  std::error_code ec;
  refuse_resume_with_restart(resume, restart);
  if (resume || restart || !std::filesystem::is_regular_file(path, ec) || std::filesystem::file_size(path, ec) == 0) {
    try {
      if (restart) remove_output_file(path);
    } catch (const OutputError& e) {
      throw InputError(out_where(out_dir) + e.what());
    }
    return;
  }
  throw InputError(out_where(out_dir) + path +
                   " holds the evaluations of an earlier run: pass --resume to reuse them or --restart to discard them");
}

void claim_on_writer(const cluster::Session* session, const std::string& out_dir, bool resume, bool restart,
                     std::optional<OutputDirectoryLock>& lock, const OutputClaim& claim) {
  std::string verdict;
  if (session == nullptr || session->root()) {
    try {
      try {
        lock.emplace(out_dir);
      } catch (const OutputError& e) {
        throw InputError(out_where(out_dir) + e.what());
      }
      claim_output_directory(out_dir, claim);
      refuse_to_truncate_log(out_dir, resume, restart);
      take_directory(out_dir, claim, restart);
    } catch (const InputError& e) {
      verdict = e.what();
    }
  }
  if (session != nullptr) session->broadcast(verdict);
  if (!verdict.empty()) throw InputError(verdict);
}

}  // namespace sadfor::app

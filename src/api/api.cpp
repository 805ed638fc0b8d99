// The public API (include/cagemark/*.h): a thin layer over the pipeline that keeps every
// internal and third-party type inside the shared library and turns the internal error
// hierarchy into cagemark::api::Error.
#include <cstdlib>
#include <memory>
#include <new>

#include "cagemark/cagemark.h"
#include "core/bits.h"
#include "core/error.h"
#include "core/file_io.h"
#include "core/key_text.h"
#include "core/version.h"
#include "formats/asset.h"
#include "pipeline/convert.h"
#include "pipeline/embed.h"
#include "pipeline/verify.h"
#include "record/record.h"

namespace cagemark::api {

namespace {

/// Runs `f`, rethrowing every failure as api::Error with the CLI's exit code.
template <typename F>
auto guarded(F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const cagemark::Error& e) {
    throw Error(static_cast<int>(e.code()), exit_code_name(e.code()), e.what());
  } catch (const std::bad_alloc&) {
    throw Error(static_cast<int>(ExitCode::Internal), "internal", "out of memory");
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw Error(static_cast<int>(ExitCode::Internal), "internal", e.what());
  }
}

Bytes bytes_of(const Key& key) { return Bytes(key.bytes.begin(), key.bytes.end()); }

EmbedOptions embed_options(const EmbedSettings& s, const Key& key) {
  EmbedOptions o;
  o.input = s.input;
  o.output = s.output;
  o.record = s.record;
  if (s.bits < 1 || s.bits > 64)
    throw UsageError("bits must be 1..64, got " + std::to_string(s.bits));
  o.watermark.bits = static_cast<std::size_t>(s.bits);
  o.watermark.alpha = s.strength;
  if (s.paper) o.watermark.set_paper();
  if (s.message.empty()) throw UsageError("embed needs a message");
  o.message = parse_message(s.message, o.watermark.bits);
  o.key = key_from_text(std::string(key.bytes.begin(), key.bytes.end()), "the Key");
  o.self_check = s.self_check;
  o.distortion = s.distortion;
  return o;
}

}  // namespace

const char* version() noexcept { return tool_version(); }

Key Key::from_file(const std::string& path) {
  return guarded([&] {
    const Bytes b = read_key_file(path);
    return Key{std::vector<std::uint8_t>(b.begin(), b.end())};
  });
}

Key Key::from_text(const std::string& text) {
  return guarded([&] {
    const Bytes b = key_from_text(text, "the given text");
    return Key{std::vector<std::uint8_t>(b.begin(), b.end())};
  });
}

std::string key_id(const Key& key) {
  return guarded([&] { return cagemark::key_id(bytes_of(key)); });
}

EmbedResult embed(const EmbedSettings& settings, const Key& key) {
  return guarded([&] {
    const EmbedReport r = embed_file(embed_options(settings, key));
    const nlohmann::json j = r.to_json();
    EmbedResult out;
    out.output = r.output;
    out.record = r.record;
    out.files = r.files;
    out.cages_marked = r.cages.size();
    out.cages_skipped = r.skipped.size();
    if (j.contains("distortion") && j["distortion"].is_object() && j["distortion"].contains("l2"))
      out.distortion_l2 = j["distortion"]["l2"].get<double>();
    out.json = j.dump();
    return out;
  });
}

VerifyResult verify(const VerifySettings& settings, const Key& key) {
  return guarded([&] {
    VerifyOptions o;
    o.suspect = settings.suspect;
    o.record = settings.record;
    o.key = bytes_of(key);
    o.threshold = settings.max_false_alarm;
    const nlohmann::json j = verify_file(o).to_json();
    VerifyResult out;
    out.detected = j.value("detected", false);
    out.message_hex = j.value("message", std::string());
    out.bits_total = j.value("bits_total", std::size_t{0});
    out.bits_matched = j.value("bits_matched", std::size_t{0});
    out.false_alarm_probability = j.value("false_alarm_probability", 1.0);
    out.correspondence = j.value("correspondence", std::string());
    out.json = j.dump();
    return out;
  });
}

RecordInfo read_record(const std::string& path, const Key& key) {
  return guarded([&] {
    const Record r = parse_record(read_file(path), bytes_of(key));
    RecordInfo info;
    info.format_version = r.format_version;
    info.key_id = r.key_id;
    info.asset_format = r.asset_format;
    info.output_path = r.output_path;
    for (const CageRecord& c : r.cages)
      info.cages.push_back({c.label, c.original.num_vertices(), c.original.topology.num_faces(),
                            bits_to_hex(c.message), c.message.size()});
    return info;
  });
}

AssetInfo read_asset_info(const std::string& path) {
  return guarded([&] {
    const std::unique_ptr<Asset> a = read_asset(path);
    AssetInfo info;
    info.format = asset_format_name(a->format);
    for (const AssetMesh& m : a->meshes) {
      Cage c = m.cage;
      resolve_default_scheme(c);
      info.meshes.push_back({m.label, c.num_vertices(), c.topology.num_faces(),
                             scheme_name(c.tags.scheme), c.tags.creases.size(),
                             c.tags.corners.size(), c.tags.holes.size()});
    }
    return info;
  });
}

std::vector<std::string> convert_asset(const std::string& input, const std::string& output) {
  return guarded([&] { return convert_file(input, output).files; });
}

}  // namespace cagemark::api

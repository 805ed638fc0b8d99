// Marks a cage, verifies the marked copy and an attack-free copy of the original, reads the
// record back — through the installed public API only.
//   consumer INPUT MARKED_OUTPUT
#include <cagemark/cagemark.h>

#include <cstdio>

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s INPUT MARKED_OUTPUT\n", argv[0]);
    return 2;
  }
  namespace cm = cagemark::api;
  try {
    const cm::Key key = cm::Key::from_text("example key, not for production use");
    const cm::AssetInfo info = cm::read_asset_info(argv[1]);
    std::printf("cagemark %s: %s, %zu mesh(es), first %zu vertices (%s)\n", cm::version(),
                info.format.c_str(), info.meshes.size(), info.meshes.at(0).vertices,
                info.meshes.at(0).scheme.c_str());

    cm::EmbedSettings e;
    e.input = argv[1];
    e.output = argv[2];
    e.message = "hex:c0ffee42";
    const cm::EmbedResult marked = cm::embed(e, key);
    std::printf("marked %zu cage(s) into %s, record %s\n", marked.cages_marked,
                marked.output.c_str(), marked.record.c_str());

    const cm::VerifyResult v = cm::verify({marked.output, marked.record, 1e-6}, key);
    std::printf("verify marked: %s, %zu/%zu bits, message %s, false alarm %.3g\n",
                v.detected ? "DETECTED" : "not detected", v.bits_matched, v.bits_total,
                v.message_hex.c_str(), v.false_alarm_probability);
    const cm::VerifyResult o = cm::verify({argv[1], marked.record, 1e-6}, key);
    std::printf("verify original: %s\n", o.detected ? "DETECTED" : "not detected");

    const cm::RecordInfo r = cm::read_record(marked.record, key);
    std::printf("record v%d, key id %s, message %s\n", r.format_version, r.key_id.c_str(),
                r.cages.at(0).message_hex.c_str());
    try {
      (void)cm::read_record(marked.record, cm::Key::from_text("another key of sixteen+ bytes"));
      std::printf("ERROR: a record was read with the wrong key\n");
      return 1;
    } catch (const cm::Error& err) {
      std::printf("wrong key refused (exit code %d, %s)\n", err.exit_code(), err.kind().c_str());
    }
    return v.detected && !o.detected ? 0 : 1;
  } catch (const cm::Error& err) {
    std::fprintf(stderr, "consumer: %s error (%d): %s\n", err.kind().c_str(), err.exit_code(),
                 err.what());
    return err.exit_code();
  }
}

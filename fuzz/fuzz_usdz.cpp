// libFuzzer target: USDZ packages (formats/usd/usdz: end record, central directory, local
// headers, CRC-32; then the USD layers inside), the package re-written with moved points and
// read again; every archive that reads is also re-packed unchanged and must read back equal.
#include "formats/usd/usdz.h"
#include "fuzz/fuzz_asset.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace cagemark;
  fuzz::fuzz_asset(data, size, ".usdz", [](const std::string& p, const std::string& b) {
    return read_usdz_asset(b, p);
  });
  fuzz::guarded([&] {
    const ZipArchive z = read_zip(fuzz::as_string(data, size), "in.usdz");
    std::vector<std::string> contents;
    for (const ZipMember& m : z.members) contents.push_back(z.data(m));
    const ZipArchive back = read_zip(write_zip(z, contents), "out.usdz");
    fuzz::require(back.members.size() == z.members.size(), "a re-packed archive keeps its members");
    for (std::size_t i = 0; i < z.members.size(); ++i)
      fuzz::require(
          back.data(back.members[i]) == contents[i] && back.members[i].data_offset % 64 == 0,
          "re-packed members keep their bytes, 64-byte aligned");
  });
  return 0;
}

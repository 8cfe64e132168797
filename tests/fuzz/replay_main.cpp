// Replays files through one fuzz harness without libFuzzer (the normal build and its test
// suite: the seeds and every input a fuzzer once found, tests/fuzz/regressions/READER/). Each
// argument is a file or a folder of files; after --valid, each must also be read without an
// error (the seeds: a harness whose seeds all fail would fuzz nothing). Then every input is read
// once more with stderr sent to a file, which must stay empty: a reader prints nothing itself
// (the one-line contract; OpenCV's decoders for BMP, HDR, JPEG 2000 and DICOM did). Exit 0 when
// every input ends as the harness expects.
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerInitialize(int* argc, char*** argv);
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);
extern "C" const char* VisgraspFuzzLastError();

int main(int argc, char** argv) {
  LLVMFuzzerInitialize(&argc, &argv);
  std::vector<std::pair<std::filesystem::path, bool>> files;  // (file, must be valid)
  bool valid = false;
  for (int i = 1; i < argc; ++i) {
    const std::filesystem::path p = argv[i];
    if (p == "--valid") {
      valid = true;
    } else if (std::filesystem::is_directory(p)) {
      for (const auto& e : std::filesystem::directory_iterator(p))
        if (e.is_regular_file()) files.emplace_back(e.path(), valid);
    } else if (std::filesystem::exists(p)) {
      files.emplace_back(p, valid);
    } else if (valid) {  // the seeds must be there
      std::fprintf(stderr, "replay: %s: no such file or folder\n", argv[i]);
      return 1;
    }  // else a reader without regressions yet
  }
  int failed = 0;
  for (const auto& [f, must_be_valid] : files) {
    std::ifstream in(f, std::ios::binary);
    const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(data.data()), data.size());
    if (must_be_valid && *VisgraspFuzzLastError() != 0) {
      std::fprintf(stderr, "replay: %s: a seed that does not read: %s\n", f.c_str(),
                   VisgraspFuzzLastError());
      ++failed;
    }
  }
  // The second pass, stderr in a file: after a crash in the first pass its report went to the
  // terminal as usual.
  std::FILE* sink = std::tmpfile();
  const int saved = dup(2);
  if (sink == nullptr || saved < 0) {
    std::fprintf(stderr, "replay: cannot redirect stderr\n");
    return 1;
  }
  for (const auto& [f, must_be_valid] : files) {
    std::ifstream in(f, std::ios::binary);
    const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::fflush(stderr);
    if (ftruncate(fileno(sink), 0) != 0 || lseek(fileno(sink), 0, SEEK_SET) != 0) return 1;
    dup2(fileno(sink), 2);
    LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(data.data()), data.size());
    std::fflush(stderr);
    dup2(saved, 2);
    const off_t printed = lseek(fileno(sink), 0, SEEK_END);
    if (printed > 0) {
      std::string text(static_cast<size_t>(std::min<off_t>(printed, 300)), '\0');
      if (pread(fileno(sink), text.data(), text.size(), 0) < 0) text.clear();
      std::fprintf(stderr, "replay: %s: the reader printed %lld bytes on stderr: %s\n", f.c_str(),
                   static_cast<long long>(printed), text.c_str());
      ++failed;
    }
  }
  std::printf("replayed %zu inputs\n", files.size());
  return files.empty() || failed > 0 ? 1 : 0;
}

// SPDX-License-Identifier: BSD-3-Clause
// Runs the fuzz target over files and folders (the committed seed corpus and
// any crash reproducer), without libFuzzer: so every compiler builds it, and
// ctest replays the corpus on each run. Exit 0 when all inputs pass; a broken
// invariant aborts inside the target, naming it.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

int main(int argc, char* argv[])
{
  namespace fs = std::filesystem;
  std::vector<fs::path> files;
  for (int i = 1; i < argc; ++i)
  {
    const fs::path p(argv[i]);
    if (fs::is_directory(p))
    {
      for (const auto& e : fs::directory_iterator(p))
      {
        if (e.is_regular_file())
        {
          files.push_back(e.path());
        }
      }
    }
    else if (fs::is_regular_file(p))
    {
      files.push_back(p);
    }
    else
    {
      std::fprintf(stderr, "cqFuzzReplay: no such file or folder: %s\n", argv[i]);
      return 2;
    }
  }
  if (files.empty())
  {
    std::fprintf(stderr, "cqFuzzReplay: no inputs (usage: cqFuzzReplay FILE|DIR ...)\n");
    return 2;
  }
  for (const fs::path& f : files)
  {
    std::ifstream in(f, std::ios::binary);
    const std::vector<uint8_t> bytes(
      (std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    LLVMFuzzerTestOneInput(bytes.data(), bytes.size());
  }
  std::printf("cqFuzzReplay: %zu inputs passed\n", files.size());
  return 0;
}

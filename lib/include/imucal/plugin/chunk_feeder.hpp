#pragma once
// Zero-copy framing for push readers: a reader parses complete messages straight out of the
// caller's chunk (a whole mapped file, or a serial read); only an incomplete tail is copied,
// so memory stays at one message whatever the file size.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace imucal::plugin {

class ChunkFeeder {
 public:
  /// parse(p, n, abs, at_end) consumes complete messages from p[0..n) (abs = file offset of
  /// p[0]) and returns how many bytes it consumed; it may stop early to wait for more.
  template <class Parse>
  void feed(std::span<const std::byte> in, Parse&& parse) {
    const auto* p = reinterpret_cast<const std::uint8_t*>(in.data());
    std::size_t n = in.size();
    while (!tail_.empty() && n > 0) {
      // Finish the pending message from the tail, 64 KiB at a time.
      const std::size_t take = n < 65536 ? n : 65536;
      tail_.insert(tail_.end(), p, p + take);
      const std::size_t old = tail_.size() - take;
      const std::size_t used = parse(tail_.data(), tail_.size(), abs_, false);
      abs_ += used;
      if (used >= old) {
        // Everything buffered before this step is done: go on zero-copy in the caller's chunk.
        const std::size_t from_in = used - old;
        tail_.clear();
        p += from_in;
        n -= from_in;
        break;
      }
      tail_.erase(tail_.begin(), tail_.begin() + static_cast<std::ptrdiff_t>(used));
      p += take;
      n -= take;
    }
    if (tail_.empty() && n > 0) {
      const std::size_t used = parse(p, n, abs_, false);
      abs_ += used;
      tail_.assign(p + used, p + n);
    }
  }

  template <class Parse>
  void finish(Parse&& parse) {
    const std::size_t used = parse(tail_.data(), tail_.size(), abs_, true);
    abs_ += used;
    tail_.erase(tail_.begin(), tail_.begin() + static_cast<std::ptrdiff_t>(used));
  }

  std::size_t pending() const { return tail_.size(); }
  std::uint64_t offset() const { return abs_; }  ///< file offset of the first unconsumed byte

 private:
  std::vector<std::uint8_t> tail_;
  std::uint64_t abs_ = 0;
};

}  // namespace imucal::plugin

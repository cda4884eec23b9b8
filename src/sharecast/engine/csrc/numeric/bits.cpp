// sharecast.wire's LSB-first bit packing at a fixed width of 1..64 bits (formerly numba,
// wire/_bits.py): value i occupies stream bits [i·b, (i+1)·b), worked on native 64-bit words.
#include "common.hpp"

namespace scn {

void register_bits(nb::module_& m) {
  // Pack vals (uint64) into out (uint64 words, every word written); returns the first index
  // of a value above maxval (nothing after it is written), or -1.
  m.def("pack", [](nb::handle vals_, int width, u64 maxval, nb::handle out_) -> int64_t {
    if (width < 1 || width > 64) fail("bit width must be 1..64");
    In vals = in_array(vals_, DT::u64, 1, "vals");
    Out out = out_array(out_, DT::u64, 1, "out");
    const int64_t n = count_of(vals);
    const u128 need = (static_cast<u128>(n) * static_cast<u128>(width) + 63) / 64;
    if (static_cast<u128>(count_of(out)) < need) fail("out holds too few words");
    const u64* pv = cdata<u64>(vals);
    u64* po = wdata<u64>(out);
    nb::gil_scoped_release rel;
    const u64 w = static_cast<u64>(width);
    u64 acc = 0, nacc = 0;
    int64_t wi = 0;
    for (int64_t i = 0; i < n; ++i) {
      const u64 v = pv[i];
      if (v > maxval) return i;
      acc |= v << nacc;  // nacc < 64 here
      nacc += w;
      if (nacc >= 64) {
        po[wi++] = acc;
        nacc -= 64;
        acc = nacc > 0 ? v >> (w - nacc) : 0;  // 0 < w − nacc < 64
      }
    }
    if (nacc > 0) po[wi] = acc;
    return -1;
  });

  // Unpack count values from the word stream main ++ tail; returns the first index of a
  // value above maxval, or -1 (every value is written).
  m.def("unpack", [](nb::handle main_, nb::handle tail_, int width, int64_t count, u64 maxval,
                     nb::handle out_) -> int64_t {
    if (width < 1 || width > 64) fail("bit width must be 1..64");
    if (count < 0) fail("count must be >= 0");
    In mainw = in_array(main_, DT::u64, 1, "main"), tail = in_array(tail_, DT::u64, 1, "tail");
    Out out = out_array(out_, DT::u64, 1, "out");
    const int64_t nmain = count_of(mainw), ntail = count_of(tail);
    const u128 need = (static_cast<u128>(count) * static_cast<u128>(width) + 63) / 64;
    if (static_cast<u128>(nmain) + static_cast<u128>(ntail) < need)
      fail("main and tail hold too few words");
    if (count_of(out) < count) fail("out is too short");
    const u64* pm = cdata<u64>(mainw);
    const u64* pt = cdata<u64>(tail);
    u64* po = wdata<u64>(out);
    nb::gil_scoped_release rel;
    const u64 w = static_cast<u64>(width);
    const u64 um = static_cast<u64>(nmain);
    const u64 mask = width == 64 ? ~u64(0) : (u64(1) << w) - 1;
    int64_t bad = -1;
    u64 bitpos = 0;
    for (int64_t i = 0; i < count; ++i) {
      const u64 wi = bitpos >> 6, off = bitpos & 63;
      const u64 lo = wi < um ? pm[wi] : pt[wi - um];
      u64 v = lo >> off;
      if (off + w > 64) {  // off > 0: the value continues in the next word
        const u64 wj = wi + 1;
        const u64 hi = wj < um ? pm[wj] : pt[wj - um];
        v |= hi << (64 - off);
      }
      v &= mask;
      if (v > maxval && bad < 0) bad = i;
      po[i] = v;
      bitpos += w;
    }
    return bad;
  });
}

}  // namespace scn

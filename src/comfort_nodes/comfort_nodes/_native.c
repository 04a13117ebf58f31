/* Compiled kernels of the comfort suite, loaded with ctypes by comfort_nodes/native.py.
 *
 * One pass each, no Python per record or per sample; the callers keep every check and every error
 * message (native.py validates shapes and dtypes, the Python code decides what is an issue).
 *
 * - ck_scan_records: walk the records of one decompressed MCAP chunk (MCAP specification, "Records":
 *   opcode u8, length u64 LE, body; a Message body is channel u16, sequence u32, log_time u64,
 *   publish_time u64, data), decoding little-endian CDR sensor_msgs/Imu (stamp, linear_acceleration)
 *   and nav_msgs/Odometry (stamp, pose.position.x, twist.linear.x) on the channels marked in decode[].
 * - ck_read_chunks: the walk of the top-level records of a file block: zstd chunks decompressed, CRC
 *   checked and scanned, in one call per block (no Python per chunk).
 * - ck_group_by_channel: stable counting sort of the scanned rows by channel id.
 * - ck_running_ms_max: ISO 2631-1 eq. 2 and 3 running mean squares (the arithmetic of
 *   statistics.iso2631.LinearRunningRms / ExponentialRunningRms.process_ms), their maxima.
 * - ck_prepare_segments / ck_add_periodograms: Welch segments (mean removed, windowed) and the
 *   running sum of one-sided periodograms (scipy.signal.welch's definition; FFT stays in scipy).
 * - ck_sosfilt_channels: several channels, each through its own second-order sections, advanced
 *   together (scipy.signal.sosfilt's arithmetic per channel, bit for bit).
 *
 * Little-endian host assumed (checked by native.py). Built without -ffast-math and with
 * -ffp-contract=off so that every addition and multiplication is the IEEE operation written here.
 * A plain C library rather than numba: numba's LLVM costs ~108 MB of resident memory in every process
 * that loads a kernel, which the 10 GB-bag memory goal (< 500 MB) cannot afford.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define OP_MESSAGE 0x05
#define MSG_HEAD 31
#define MSG_MIN_LEN 22
#define IMU_TAIL 296
#define ACC_REL 200
#define TWIST_REL (8 * (3 + 4 + 36))
#define DECODE_IMU 1
#define DECODE_ODOMETRY 2
#define WALK_OK 0
#define WALK_HEADER_CUT 1
#define WALK_OVERRUN 2

static inline uint64_t ld64(const uint8_t *b, int64_t p) { uint64_t v; memcpy(&v, b + p, 8); return v; }
static inline int64_t ld32(const uint8_t *b, int64_t p) { uint32_t v; memcpy(&v, b + p, 4); return (int64_t)v; }

static inline int64_t stamp_ns(const uint8_t *b, int64_t o) {
    int64_t sec = ld32(b, o + 4);
    if (sec >= ((int64_t)1 << 31)) sec -= ((int64_t)1 << 32);
    return sec * 1000000000LL + ld32(b, o + 8);
}

/* rows: (8, cap) int64, row-major (one contiguous column per field): offset, length, channel,
 * log_time, publish_time, stamp_ns, frame_id length, decoded. acc: (cap, 3) float64.
 * others: (ocap, 3) int64 (opcode, offset, length). res[0..3] = n, k, status, stop. */
void ck_scan_records(const uint8_t *buf, int64_t size, int64_t lo, int64_t hi, const uint8_t *decode,
                     int64_t *rows, int64_t cap, double *acc, int64_t n, int64_t *others, int64_t k,
                     int64_t *res) {
    int64_t p = lo, status = WALK_OK;
    while (p < hi) {
        if (p + 9 > hi) { status = WALK_HEADER_CUT; break; }
        uint64_t ln = ld64(buf, p + 1);
        if (ln > (uint64_t)(hi - p - 9)) { status = WALK_OVERRUN; break; }
        int64_t m = (int64_t)ln;
        uint8_t op = buf[p];
        if (op == OP_MESSAGE) {
            if (m >= MSG_MIN_LEN) {
                int64_t c = (int64_t)buf[p + 9] | ((int64_t)buf[p + 10] << 8);
                rows[0 * cap + n] = p;
                rows[1 * cap + n] = m;
                rows[2 * cap + n] = c;
                rows[3 * cap + n] = (int64_t)ld64(buf, p + 15);
                rows[4 * cap + n] = (int64_t)ld64(buf, p + 23);
                rows[7 * cap + n] = 0;
                int64_t o = p + MSG_HEAD, dl = m - MSG_MIN_LEN;
                uint8_t kind = decode[c];
                if (o + dl <= size && dl >= 4 && buf[o] == 0 && buf[o + 1] == 1) {
                    if (kind == DECODE_IMU && dl >= 4 + 12 + 1 + IMU_TAIL) {
                        int64_t fl = ld32(buf, o + 12);
                        int64_t d = 4 + ((12 + fl + 7) / 8) * 8;
                        if (fl >= 1 && d + IMU_TAIL <= dl) {
                            rows[5 * cap + n] = stamp_ns(buf, o);
                            rows[6 * cap + n] = fl;
                            rows[7 * cap + n] = 1;
                            memcpy(acc + 3 * n, buf + o + d + ACC_REL, 24);
                        }
                    } else if (kind == DECODE_ODOMETRY && dl >= 4 + 20 + 8 * 49) {
                        int64_t l1 = ld32(buf, o + 12);
                        int64_t p2 = ((12 + l1 + 3) / 4) * 4; /* child_frame_id, from the payload start */
                        if (l1 >= 1 && p2 + 8 <= dl) {
                            int64_t l2 = ld32(buf, o + 4 + p2);
                            int64_t p3 = 4 + ((p2 + 4 + l2 + 7) / 8) * 8; /* pose.pose.position */
                            if (l2 >= 1 && p3 + TWIST_REL + 8 * 42 <= dl) {
                                rows[5 * cap + n] = stamp_ns(buf, o);
                                rows[6 * cap + n] = l1;
                                rows[7 * cap + n] = 1;
                                memcpy(acc + 3 * n, buf + o + p3, 8);             /* chainage */
                                memcpy(acc + 3 * n + 1, buf + o + p3 + TWIST_REL, 8); /* speed */
                                acc[3 * n + 2] = 0.0;
                            }
                        }
                    }
                }
                n++;
            }
        } else {
            others[3 * k] = op;
            others[3 * k + 1] = p;
            others[3 * k + 2] = m;
            k++;
        }
        p += 9 + m;
    }
    res[0] = n;
    res[1] = k;
    res[2] = status;
    res[3] = p;
}

/* ck_read_chunks: the top-level walk of a block of an MCAP file (MCAP specification, "Chunk":
 * message_start_time u64, message_end_time u64, uncompressed_size u64, uncompressed_crc u32,
 * compression string (u32 length + bytes), records (u64 length + bytes); "Message Index" records
 * follow a chunk). For each well-formed chunk in blk[0:blen] (which starts at a record header):
 * zstd frame (or uncompressed) -> gbuf[gused:], CRC-32 checked, its records scanned into rows exactly as
 * ck_scan_records does. Message Index records are skipped (the scan does not need them). It stops,
 * without consuming it, at any record it does not handle this way (any other opcode, a bad length,
 * another compression, a frame whose size, content or CRC is not right, no room): the caller's
 * general path then reads that record and names any problem. It also stops after a chunk that
 * contains other records (schema, channel) or whose walk did not end cleanly, so the caller handles
 * those, and once gused >= gstop.
 * Function pointers: ZSTD_decompressDCtx, ZSTD_getFrameContentSize, ZSTD_isError (libzstd) and an
 * ISA-L crc32_gzip_refl(init, buf, len), both looked up by native.py.
 * chunks (ccap, 5): lo, size, file offset, start, end. res: consumed, gused, n, nchunks, k, status,
 * stop, reason (STOP_*), and for STOP_ROOM the uncompressed size of the chunk that did not fit. */
typedef size_t (*zstd_dec_fn)(void *, void *, size_t, const void *, size_t);
typedef unsigned long long (*zstd_fcs_fn)(const void *, size_t);
typedef unsigned (*zstd_err_fn)(size_t);
typedef uint32_t (*crc_fn)(uint32_t, const unsigned char *, uint64_t);
#define OP_CHUNK 0x06
#define OP_MSG_INDEX 0x07
#define MAX_RECORD ((uint64_t)1 << 34)
#define STOP_BLOCK_END 0
#define STOP_RECORD 1
#define STOP_CHUNK 2
#define STOP_GROUP_FULL 3
#define STOP_AFTER_CHUNK 4
#define STOP_TABLE_FULL 5
#define STOP_ROOM 6

void ck_read_chunks(const uint8_t *blk, int64_t blen, int64_t file_pos, int64_t file_size,
                    void *dctx, void *f_dec, void *f_fcs, void *f_err, void *f_crc,
                    uint8_t *gbuf, int64_t gcap, int64_t gused, int64_t gstop,
                    const uint8_t *decode, int64_t *rows, int64_t cap, double *acc, int64_t n,
                    int64_t *others, int64_t ocap, int64_t *chunks, int64_t ccap, int64_t *res) {
    zstd_dec_fn dec = (zstd_dec_fn)f_dec;
    zstd_fcs_fn fcs = (zstd_fcs_fn)f_fcs;
    zstd_err_fn err = (zstd_err_fn)f_err;
    crc_fn crc32 = (crc_fn)f_crc;
    int64_t p = 0, nc = 0, k = 0, status = WALK_OK, stop = 0, reason = STOP_BLOCK_END, need = 0;
    while (1) {
        if (gused >= gstop) { reason = STOP_GROUP_FULL; break; }
        if (p + 9 > blen) { reason = STOP_BLOCK_END; break; }
        uint8_t op = blk[p];
        uint64_t ln = ld64(blk, p + 1);
        if (ln > MAX_RECORD || file_pos + p + 9 + (int64_t)ln > file_size || (op != OP_CHUNK && op != OP_MSG_INDEX)) {
            reason = STOP_RECORD;
            break;
        }
        if (p + 9 + (int64_t)ln > blen) { reason = STOP_BLOCK_END; break; }
        if (op == OP_MSG_INDEX) { p += 9 + (int64_t)ln; continue; }
        if (nc >= ccap) { reason = STOP_TABLE_FULL; break; }
        const uint8_t *b = blk + p + 9;
        int64_t m = (int64_t)ln;
        if (m < 32 + 8) { reason = STOP_CHUNK; break; }
        uint64_t usize = ld64(b, 16);
        uint32_t want_crc = (uint32_t)ld32(b, 24);
        int64_t clen = ld32(b, 28);
        if (32 + clen + 8 > m) { reason = STOP_CHUNK; break; }
        uint64_t csize = ld64(b, 32 + clen);
        const uint8_t *data = b + 32 + clen + 8;
        if (csize > (uint64_t)(m - 32 - clen - 8) || usize >= MAX_RECORD || ld64(b, 0) >> 63 || ld64(b, 8) >> 63) {
            reason = STOP_CHUNK;
            break;
        }
        if ((int64_t)usize > gcap - gused || n + (int64_t)usize / MSG_HEAD + 1 > cap || (int64_t)usize / 9 + 1 > ocap) {
            reason = STOP_ROOM; /* res[8]: the uncompressed size that needs room */
            need = (int64_t)usize;
            break;
        }
        uint8_t *dst = gbuf + gused;
        if (clen == 0) {
            if (csize != usize) { reason = STOP_CHUNK; break; }
            memcpy(dst, data, (size_t)usize);
        } else if (clen == 4 && memcmp(b + 32, "zstd", 4) == 0) {
            if (fcs(data, (size_t)csize) != usize) { reason = STOP_CHUNK; break; }
            size_t got = dec(dctx, dst, (size_t)usize, data, (size_t)csize);
            if (err(got) || got != (size_t)usize) { reason = STOP_CHUNK; break; }
        } else {
            reason = STOP_CHUNK;
            break;
        }
        if (want_crc && crc32(0, dst, usize) != want_crc) { reason = STOP_CHUNK; break; }
        int64_t sres[4];
        ck_scan_records(gbuf, gcap, gused, gused + (int64_t)usize, decode, rows, cap, acc, n, others, 0, sres);
        n = sres[0];
        k = sres[1];
        status = sres[2];
        stop = sres[3];
        chunks[5 * nc] = gused;
        chunks[5 * nc + 1] = (int64_t)usize;
        chunks[5 * nc + 2] = file_pos + p;
        chunks[5 * nc + 3] = (int64_t)ld64(b, 0);
        chunks[5 * nc + 4] = (int64_t)ld64(b, 8);
        nc++;
        gused += (int64_t)usize;
        p += 9 + m;
        if (k || status != WALK_OK) { reason = STOP_AFTER_CHUNK; break; }
    }
    res[0] = p;
    res[1] = gused;
    res[2] = n;
    res[3] = nc;
    res[4] = k;
    res[5] = status;
    res[6] = stop;
    res[7] = reason;
    res[8] = need;
}

/* rows (8, cap) with n used -> out (8, n) and out_acc (n, 3) by channel id ascending, file order
 * kept within a channel; groups (gcap, 3): channel, start, end. Returns the number of groups, or
 * -(number needed) when gcap is too small (nothing written), or -1 - INT32_MAX on allocation failure. */
int64_t ck_group_by_channel(const int64_t *rows, int64_t cap, const double *acc, int64_t n, int64_t *out,
                            double *out_acc, int64_t *groups, int64_t gcap) {
    int64_t top = 0;
    for (int64_t i = 0; i < n; i++) if (rows[2 * cap + i] > top) top = rows[2 * cap + i];
    int64_t *counts = calloc((size_t)top + 1, sizeof(int64_t));
    if (!counts) return -1 - (int64_t)INT32_MAX;
    for (int64_t i = 0; i < n; i++) counts[rows[2 * cap + i]]++;
    int64_t ng = 0;
    for (int64_t c = 0; c <= top; c++) if (counts[c]) ng++;
    if (ng > gcap) { free(counts); return -ng; }
    int64_t g = 0, a = 0;
    for (int64_t c = 0; c <= top; c++) {
        if (!counts[c]) continue;
        groups[3 * g] = c;
        groups[3 * g + 1] = a;
        groups[3 * g + 2] = a + counts[c];
        int64_t cnt = counts[c];
        counts[c] = a; /* next slot of channel c */
        a += cnt;
        g++;
    }
    /* destination of every row first, then one column at a time (sequential reads, one write
     * stream per channel: ~3x faster than scattering all 8 fields of a row at once) */
    int64_t *dest = malloc((size_t)(n ? n : 1) * sizeof(int64_t));
    if (!dest) { free(counts); return -1 - (int64_t)INT32_MAX; }
    for (int64_t i = 0; i < n; i++) dest[i] = counts[rows[2 * cap + i]]++;
    for (int f = 0; f < 8; f++) {
        const int64_t *src = rows + f * cap;
        int64_t *dst = out + f * n;
        for (int64_t i = 0; i < n; i++) dst[dest[i]] = src[i];
    }
    for (int64_t i = 0; i < n; i++) memcpy(out_acc + 3 * dest[i], acc + 3 * i, 24);
    free(dest);
    free(counts);
    return ng;
}

/* x (ch, n) weighted acceleration (non-finite fed as 0); ok (n) or NULL (all); tail (ch, nw) the last
 * nw squared samples, oldest first; s (ch) moving sum; zi (ch) exponential state; b0, a1 the
 * exponential filter. lin/ex (ch): maxima over the ok samples (NaN propagates). Returns n_ok. */
int64_t ck_running_ms_max(const double *x, int64_t ch, int64_t n, const uint8_t *ok, double *tail, int64_t nw,
                          double *s, double *zi, double b0, double a1, double *lin, double *ex) {
    int64_t n_ok = 0;
    for (int64_t i = 0; i < n; i++) if (!ok || ok[i]) n_ok++;
    for (int64_t c = 0; c < ch; c++) {
        const double *xc = x + c * n;
        double *tc = tail + c * nw;
        double acc = s[c], z = zi[c], m_l = -INFINITY, m_e = -INFINITY;
        int nan_l = 0, nan_e = 0;
        for (int64_t i = 0; i < n; i++) {
            double v = xc[i];
            double x2 = isfinite(v) ? v * v : 0.0;
            double old;
            if (i < nw) {
                old = tc[i];
            } else {
                double w = xc[i - nw];
                old = isfinite(w) ? w * w : 0.0;
            }
            acc = acc + (x2 - old);
            double y = z + b0 * x2;
            z = 0.0 * x2 - a1 * y;
            if (!ok || ok[i]) {
                double ml = (acc > 0.0 || isnan(acc) ? acc : 0.0) / (double)nw;
                double me = (y > 0.0 || isnan(y)) ? y : 0.0;
                if (isnan(ml)) nan_l = 1; else if (ml > m_l) m_l = ml;
                if (isnan(me)) nan_e = 1; else if (me > m_e) m_e = me;
            }
        }
        lin[c] = nan_l ? NAN : m_l;
        ex[c] = nan_e ? NAN : m_e;
        s[c] = acc;
        zi[c] = z;
        if (n >= nw) {
            for (int64_t j = 0; j < nw; j++) { double w = xc[n - nw + j]; tc[j] = isfinite(w) ? w * w : 0.0; }
        } else {
            memmove(tc, tc + n, (size_t)(nw - n) * sizeof(double));
            for (int64_t j = 0; j < n; j++) { double w = xc[j]; tc[nw - n + j] = isfinite(w) ? w * w : 0.0; }
        }
    }
    return n_ok;
}

/* x (ch, m) -> out (k, ch, n): segment j = x[:, starts[j] : starts[j] + n], mean removed per channel,
 * times win; good[j] = 0 when the segment holds a NaN or inf. */
void ck_prepare_segments(const double *x, int64_t ch, int64_t m, const int64_t *starts, int64_t k, int64_t n,
                         const double *win, double *out, uint8_t *good) {
    for (int64_t j = 0; j < k; j++) {
        good[j] = 1;
        for (int64_t a = 0; a < ch; a++) {
            const double *xs = x + a * m + starts[j];
            /* four running partial sums (the add latency, not the loads, bounds a single one), combined
             * as (s0 + s1) + (s2 + s3), then the last n % 4 samples in order */
            double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
            int64_t i = 0;
            for (; i + 4 <= n; i += 4) { s0 += xs[i]; s1 += xs[i + 1]; s2 += xs[i + 2]; s3 += xs[i + 3]; }
            double tot = (s0 + s1) + (s2 + s3);
            for (; i < n; i++) tot += xs[i];
            if (!isfinite(tot)) good[j] = 0;
            double mean = tot / (double)n;
            double *o = out + (j * ch + a) * n;
            for (i = 0; i < n; i++) o[i] = (xs[i] - mean) * win[i];
        }
    }
}

/* acc (ch, nf) += |spec[j, a, f]|^2 * scale for every good segment j in order (interior bins doubled;
 * the Nyquist bin of an even n is not); spec complex128 (k, ch, nf) as (re, im) pairs. Returns the
 * number of segments added. */
int64_t ck_add_periodograms(double *acc, int64_t ch, int64_t nf, const double *spec, int64_t k, const uint8_t *good,
                            double scale, int64_t n) {
    int64_t last = (n % 2 == 0) ? nf - 1 : nf, cnt = 0;
    for (int64_t j = 0; j < k; j++) {
        if (!good[j]) continue;
        cnt++;
        for (int64_t a = 0; a < ch; a++) {
            const double *z = spec + 2 * (j * ch + a) * nf;
            double *ac = acc + a * nf;
            for (int64_t f = 0; f < nf; f++) {
                double re = z[2 * f], im = z[2 * f + 1];
                double p = (re * re + im * im) * scale;
                if (f > 0 && f < last) p *= 2.0;
                ac[f] += p;
            }
        }
    }
    return cnt;
}

/* An importable (empty) module, so that the package's build and import machinery finds the library. */
static struct PyModuleDef native_module = {PyModuleDef_HEAD_INIT, "_native",
                                           "C kernels loaded with ctypes (comfort_nodes.native)", -1, NULL};

PyMODINIT_FUNC PyInit__native(void) { return PyModule_Create(&native_module); }

/* ck_sosfilt_channels: ch (<= 8) channels of x (ch, n) filtered in place, each by its own cascade of
 * second-order sections (sos[c]: nsec[c] rows of b0 b1 b2 a0 a1 a2, a0 == 1), state zi[c] (nsec[c], 2)
 * carried. Per channel, sample and section exactly scipy.signal.sosfilt's transposed direct form II
 * (scipy/signal/_sosfilt.pyx, _sosfilt_float):
 *     y = b0*x + z0;  z0 = (b1*x - a1*y) + z1;  z1 = b2*x - a2*y
 * so the output is bit for bit the same as sosfilt's. The channels are advanced together sample by
 * sample: channels of up to 4 sections four at a time in the lanes of AVX vectors (sos_lanes4),
 * otherwise (more sections, or no AVX) one after the other with each state in a local array. */
#define SOS_MAX_CH 8
#define SOS_MAX_SEC 8
#if defined(__GNUC__) && defined(__x86_64__)
typedef double v4d __attribute__((vector_size(32)));
typedef int64_t v4i __attribute__((vector_size(32)));

/* Up to 4 channels of up to 4 sections each, one channel per lane of an AVX vector: per lane the
 * same IEEE multiplications and additions in the same order as the scalar recurrence (no FMA: AVX
 * without the FMA extension, and -ffp-contract=off), so the same bits. A channel with fewer sections
 * has zero coefficients in the sections it lacks and its output is taken after its own last section
 * (a lane mask), so the extra sections never reach it. */
__attribute__((target("avx"))) static void sos_lanes4(double *x, int64_t ch, int64_t n, const double c[][SOS_MAX_SEC][5],
                                                      double z[][SOS_MAX_SEC][2], const int64_t *nsec) {
    v4d b0[4], b1[4], b2[4], a1[4], a2[4], z0[4], z1[4];
    v4i last[4];
    for (int s = 0; s < 4; s++) {
        for (int k = 0; k < 4; k++) {
            int on = k < ch && s < nsec[k];
            b0[s][k] = on ? c[k][s][0] : 0.0; b1[s][k] = on ? c[k][s][1] : 0.0; b2[s][k] = on ? c[k][s][2] : 0.0;
            a1[s][k] = on ? c[k][s][3] : 0.0; a2[s][k] = on ? c[k][s][4] : 0.0;
            z0[s][k] = on ? z[k][s][0] : 0.0; z1[s][k] = on ? z[k][s][1] : 0.0;
            last[s][k] = (k < ch && s == nsec[k] - 1) ? -1 : 0;
        }
    }
    double *xr[4];
    for (int k = 0; k < 4; k++) xr[k] = x + (k < ch ? k : 0) * n;
    for (int64_t i = 0; i < n; i++) {
        v4d u = {xr[0][i], xr[1][i], xr[2][i], xr[3][i]};
        v4i out = {0, 0, 0, 0};
        for (int s = 0; s < 4; s++) {
            v4d y = b0[s] * u + z0[s];
            z0[s] = b1[s] * u - a1[s] * y + z1[s];
            z1[s] = b2[s] * u - a2[s] * y;
            u = y;
            out = (out & ~last[s]) | ((v4i)y & last[s]);
        }
        v4d o = (v4d)out;
        for (int k = 0; k < ch; k++) xr[k][i] = o[k];
    }
    for (int s = 0; s < 4; s++)
        for (int k = 0; k < ch; k++)
            if (s < nsec[k]) { z[k][s][0] = z0[s][k]; z[k][s][1] = z1[s][k]; }
}
#endif

void ck_sosfilt_channels(double *x, int64_t ch, int64_t n, const int64_t *sos_ptr, const int64_t *nsec,
                         const int64_t *zi_ptr) {
    double c[SOS_MAX_CH][SOS_MAX_SEC][5];
    double z[SOS_MAX_CH][SOS_MAX_SEC][2];
    for (int64_t k = 0; k < ch; k++) {
        const double *sk = (const double *)(intptr_t)sos_ptr[k];
        const double *zk = (const double *)(intptr_t)zi_ptr[k];
        for (int64_t s = 0; s < nsec[k]; s++) {
            c[k][s][0] = sk[6 * s + 0]; c[k][s][1] = sk[6 * s + 1]; c[k][s][2] = sk[6 * s + 2];
            c[k][s][3] = sk[6 * s + 4]; c[k][s][4] = sk[6 * s + 5];
            z[k][s][0] = zk[2 * s]; z[k][s][1] = zk[2 * s + 1];
        }
    }
    int small = 1;
    for (int64_t k = 0; k < ch; k++) if (nsec[k] > 4) small = 0;
#if defined(__GNUC__) && defined(__x86_64__)
    if (small && __builtin_cpu_supports("avx")) {
        for (int64_t k0 = 0; k0 < ch; k0 += 4) /* four channels per vector */
            sos_lanes4(x + k0 * n, ch - k0 < 4 ? ch - k0 : 4, n, (const double(*)[SOS_MAX_SEC][5])c + k0, z + k0, nsec + k0);
    } else
#endif
    {
        for (int64_t i = 0; i < n; i++) {
            for (int64_t k = 0; k < ch; k++) {
                double u = x[k * n + i];
                for (int64_t s = 0; s < nsec[k]; s++) {
                    double y = c[k][s][0] * u + z[k][s][0];
                    z[k][s][0] = c[k][s][1] * u - c[k][s][3] * y + z[k][s][1];
                    z[k][s][1] = c[k][s][2] * u - c[k][s][4] * y;
                    u = y;
                }
                x[k * n + i] = u;
            }
        }
    }
    for (int64_t k = 0; k < ch; k++) {
        double *zk = (double *)(intptr_t)zi_ptr[k];
        for (int64_t s = 0; s < nsec[k]; s++) { zk[2 * s] = z[k][s][0]; zk[2 * s + 1] = z[k][s][1]; }
    }
}

/*
 * cdpr_wire.h - the cdpr-guard drive <-> guard frames in C (C11; also C++11), per docs/ipc.md.
 *
 * Wire version 2. Little-endian hosts only (x86-64, aarch64): the byte image of a frame is
 * the struct's memory. Every struct is 8-byte aligned and has no padding; the
 * _Static_asserts below pin every offset to the tables of docs/ipc.md, so a compiler that
 * lays a struct out differently fails to build instead of corrupting frames.
 *
 * iceoryx2 type details (compared on open): type names "cdpr_wire::EncoderSample.v1",
 * "cdpr_wire::TensionCommand.v1", "cdpr_wire::SupervisorStatus.v2", sizes 440 / 256 / 320,
 * alignment 8, no user header.
 *
 * CRC: CRC-32 (IEEE 802.3, reflected 0xEDB88320, as zlib's crc32()) over every byte of the
 * frame except the four CRC bytes at offset 40; cdpr_wire_seal() computes and stores it
 * (call it last), cdpr_wire_crc_ok() checks it.
 */
#ifndef CDPR_WIRE_H
#define CDPR_WIRE_H

#include <stddef.h>
#include <stdint.h>

#define CDPR_WIRE_VERSION 2u
#define CDPR_MAX_CABLES 12
#define CDPR_CRC_OFFSET 40u

enum cdpr_frame_kind {
    CDPR_KIND_ENCODER_SAMPLE = 1,
    CDPR_KIND_TENSION_COMMAND = 2,
    CDPR_KIND_SUPERVISOR_STATUS = 3
};

/* header.flags */
#define CDPR_FLAG_TENSION_MEASURED (1u << 0)

/* EncoderSample.drive_state */
enum cdpr_drive_state {
    CDPR_DRIVE_NOMINAL = 1,
    CDPR_DRIVE_FOLLOWING_GUARD = 2,
    CDPR_DRIVE_LOCAL_STOP = 3
};

/* TensionCommand.mode */
enum cdpr_command_mode {
    CDPR_CMD_MONITOR = 1,
    CDPR_CMD_RECOVERY = 2,
    CDPR_CMD_HOLD = 3,
    CDPR_CMD_SAFE_STOP = 4
};

/* SupervisorStatus.mode */
enum cdpr_supervisor_mode {
    CDPR_SUP_DISARMED = 1,
    CDPR_SUP_MONITOR = 2,
    CDPR_SUP_RECOVERY = 3,
    CDPR_SUP_HOLD = 4,
    CDPR_SUP_SAFE_STOP = 5,
    CDPR_SUP_FAULT = 6
};

/* SupervisorStatus.plan_kind and readiness_kind[i] (0 there: not evaluated) */
enum cdpr_plan_kind {
    CDPR_PLAN_NONE = 1,
    CDPR_PLAN_ELLIPSE = 2,
    CDPR_PLAN_LINEAR = 3,
    CDPR_PLAN_FALLBACK = 4,
    CDPR_PLAN_RIGID_BRAKE = 5
};

/* SupervisorStatus.alarm_flags */
#define CDPR_ALARM_NO_RECOVERY (1u << 0)
#define CDPR_ALARM_STALE_SAMPLES (1u << 1)
#define CDPR_ALARM_INVALID_INPUT (1u << 2)
#define CDPR_ALARM_FOREIGN_SESSION (1u << 3)
#define CDPR_ALARM_DRIVE_DEAD (1u << 4)
#define CDPR_ALARM_FALLBACK (1u << 5)

/* Header of every frame (48 bytes). */
typedef struct cdpr_frame_header {
    uint16_t version;     /* CDPR_WIRE_VERSION */
    uint16_t kind;        /* enum cdpr_frame_kind */
    uint32_t flags;       /* CDPR_FLAG_* */
    uint64_t session_id;  /* random per process start, never 0 */
    uint64_t seq;         /* +1 per frame of this session on this service, first is 1 */
    uint64_t t_mono_ns;   /* writer's CLOCK_MONOTONIC, ns */
    uint64_t config_hash; /* robot config hash (docs/ipc.md, canonical form) */
    uint32_t crc32;       /* CRC-32 over all other bytes of the frame */
    uint32_t reserved;    /* 0 */
} cdpr_frame_header;

/* Drive -> guard, 440 bytes. Unused slots (>= n_cables) are 0. */
typedef struct cdpr_encoder_sample {
    cdpr_frame_header header;
    uint32_t n_cables;                  /* the robot's cable count */
    uint32_t drive_state;               /* enum cdpr_drive_state */
    double angle_rad[CDPR_MAX_CABLES];  /* beta_i = (L_i0 - L_i) / r_i, rad */
    double rate_rad_s[CDPR_MAX_CABLES]; /* d beta_i / dt, rad/s */
    double tension_n[CDPR_MAX_CABLES];  /* measured, N; NaN without the flag */
    double torque_nm[CDPR_MAX_CABLES];  /* motor torque applied, N m (> 0 winds in) */
} cdpr_encoder_sample;

/* Guard -> drive, 256 bytes. */
typedef struct cdpr_tension_command {
    cdpr_frame_header header;
    uint32_t mode;        /* enum cdpr_command_mode */
    uint32_t n_cables;
    uint64_t answers_seq; /* seq of the sample answered (repeated on ticks without one) */
    double tension_n[CDPR_MAX_CABLES]; /* set-points, N */
    double torque_nm[CDPR_MAX_CABLES]; /* I beta_dd + C beta_d + r tau, N m */
} cdpr_tension_command;

/* Guard -> observers, 320 bytes. */
typedef struct cdpr_supervisor_status {
    cdpr_frame_header header;
    uint32_t mode;           /* enum cdpr_supervisor_mode */
    int32_t detected_cable;  /* -1: none */
    uint32_t plan_kind;      /* enum cdpr_plan_kind */
    uint32_t n_cables;
    uint32_t ready_mask;     /* bit i: a break of cable i now would be recoverable */
    uint32_t alarm_flags;    /* CDPR_ALARM_* */
    uint8_t readiness_kind[CDPR_MAX_CABLES];
    uint32_t reserved;
    double margin[CDPR_MAX_CABLES];
    uint64_t invalid_samples;
    uint64_t gaps;
    uint64_t duplicates;
    uint64_t deadline_misses;
    uint64_t commands_sent;
    double position_m[3];         /* estimate, world frame, m */
    double velocity_m_s[3];       /* world frame, m/s */
    double orientation_rad[3];    /* rotation vector platform -> world, rad */
    double angular_rate_rad_s[3]; /* world frame, rad/s */
} cdpr_supervisor_status;

/* ---- layout pinned to docs/ipc.md ---------------------------------------------------- */
#ifdef __cplusplus
#define CDPR_STATIC_ASSERT static_assert
#define CDPR_ALIGNOF alignof
#else
#define CDPR_STATIC_ASSERT _Static_assert
#define CDPR_ALIGNOF _Alignof
#endif
#define CDPR_AT(T, f, off, size)                                                             \
    CDPR_STATIC_ASSERT(offsetof(T, f) == (off) && sizeof(((T *)0)->f) == (size),             \
                       #T "." #f " is not at " #off " (" #size " bytes)")

CDPR_STATIC_ASSERT(sizeof(cdpr_frame_header) == 48, "header is 48 bytes");
CDPR_STATIC_ASSERT(CDPR_ALIGNOF(cdpr_frame_header) == 8, "header is 8-byte aligned");
CDPR_AT(cdpr_frame_header, version, 0, 2);
CDPR_AT(cdpr_frame_header, kind, 2, 2);
CDPR_AT(cdpr_frame_header, flags, 4, 4);
CDPR_AT(cdpr_frame_header, session_id, 8, 8);
CDPR_AT(cdpr_frame_header, seq, 16, 8);
CDPR_AT(cdpr_frame_header, t_mono_ns, 24, 8);
CDPR_AT(cdpr_frame_header, config_hash, 32, 8);
CDPR_AT(cdpr_frame_header, crc32, 40, 4);
CDPR_AT(cdpr_frame_header, reserved, 44, 4);

CDPR_STATIC_ASSERT(sizeof(cdpr_encoder_sample) == 440, "EncoderSample is 440 bytes");
CDPR_STATIC_ASSERT(CDPR_ALIGNOF(cdpr_encoder_sample) == 8, "EncoderSample is 8-byte aligned");
CDPR_AT(cdpr_encoder_sample, header, 0, 48);
CDPR_AT(cdpr_encoder_sample, n_cables, 48, 4);
CDPR_AT(cdpr_encoder_sample, drive_state, 52, 4);
CDPR_AT(cdpr_encoder_sample, angle_rad, 56, 96);
CDPR_AT(cdpr_encoder_sample, rate_rad_s, 152, 96);
CDPR_AT(cdpr_encoder_sample, tension_n, 248, 96);
CDPR_AT(cdpr_encoder_sample, torque_nm, 344, 96);

CDPR_STATIC_ASSERT(sizeof(cdpr_tension_command) == 256, "TensionCommand is 256 bytes");
CDPR_STATIC_ASSERT(CDPR_ALIGNOF(cdpr_tension_command) == 8, "TensionCommand is 8-byte aligned");
CDPR_AT(cdpr_tension_command, header, 0, 48);
CDPR_AT(cdpr_tension_command, mode, 48, 4);
CDPR_AT(cdpr_tension_command, n_cables, 52, 4);
CDPR_AT(cdpr_tension_command, answers_seq, 56, 8);
CDPR_AT(cdpr_tension_command, tension_n, 64, 96);
CDPR_AT(cdpr_tension_command, torque_nm, 160, 96);

CDPR_STATIC_ASSERT(sizeof(cdpr_supervisor_status) == 320, "SupervisorStatus is 320 bytes");
CDPR_STATIC_ASSERT(CDPR_ALIGNOF(cdpr_supervisor_status) == 8, "SupervisorStatus is 8-byte aligned");
CDPR_AT(cdpr_supervisor_status, header, 0, 48);
CDPR_AT(cdpr_supervisor_status, mode, 48, 4);
CDPR_AT(cdpr_supervisor_status, detected_cable, 52, 4);
CDPR_AT(cdpr_supervisor_status, plan_kind, 56, 4);
CDPR_AT(cdpr_supervisor_status, n_cables, 60, 4);
CDPR_AT(cdpr_supervisor_status, ready_mask, 64, 4);
CDPR_AT(cdpr_supervisor_status, alarm_flags, 68, 4);
CDPR_AT(cdpr_supervisor_status, readiness_kind, 72, 12);
CDPR_AT(cdpr_supervisor_status, reserved, 84, 4);
CDPR_AT(cdpr_supervisor_status, margin, 88, 96);
CDPR_AT(cdpr_supervisor_status, invalid_samples, 184, 8);
CDPR_AT(cdpr_supervisor_status, gaps, 192, 8);
CDPR_AT(cdpr_supervisor_status, duplicates, 200, 8);
CDPR_AT(cdpr_supervisor_status, deadline_misses, 208, 8);
CDPR_AT(cdpr_supervisor_status, commands_sent, 216, 8);
CDPR_AT(cdpr_supervisor_status, position_m, 224, 24);
CDPR_AT(cdpr_supervisor_status, velocity_m_s, 248, 24);
CDPR_AT(cdpr_supervisor_status, orientation_rad, 272, 24);
CDPR_AT(cdpr_supervisor_status, angular_rate_rad_s, 296, 24);

#undef CDPR_AT
#undef CDPR_ALIGNOF
#undef CDPR_STATIC_ASSERT

/* ---- CRC ------------------------------------------------------------------------------ */

/* Continues a CRC-32 (zlib convention: start with 0) over n bytes (bitwise, no table). */
static inline uint32_t cdpr_crc32_update(uint32_t crc, const void *data, size_t n) {
    const uint8_t *p = (const uint8_t *)data;
    uint32_t c = ~crc;
    for (size_t i = 0; i < n; i++) {
        c ^= p[i];
        for (int k = 0; k < 8; k++) {
            c = (c & 1u) ? (c >> 1) ^ 0xEDB88320u : (c >> 1);
        }
    }
    return ~c;
}

/* CRC of a whole frame of `size` bytes, skipping the CRC field at offset 40. */
static inline uint32_t cdpr_wire_crc(const void *frame, size_t size) {
    const uint8_t *p = (const uint8_t *)frame;
    uint32_t c = cdpr_crc32_update(0u, p, CDPR_CRC_OFFSET);
    return cdpr_crc32_update(c, p + CDPR_CRC_OFFSET + 4u, size - CDPR_CRC_OFFSET - 4u);
}

/* Stores the CRC in the header; call last. Use as cdpr_wire_seal(&f, sizeof f). */
static inline void cdpr_wire_seal(void *frame, size_t size) {
    ((cdpr_frame_header *)frame)->crc32 = cdpr_wire_crc(frame, size);
}

/* 1 when the stored CRC matches the frame's bytes. */
static inline int cdpr_wire_crc_ok(const void *frame, size_t size) {
    return ((const cdpr_frame_header *)frame)->crc32 == cdpr_wire_crc(frame, size);
}

#endif /* CDPR_WIRE_H */

#!/usr/bin/env python3
# An event stream made unlike evmocap's simulator, to probe the tracker on data it was not built
# around: five LEDs (1150-2820 Hz, not coplanar) as uniform discs, one event per lit pixel per
# edge (97 % of them) after an exponential latency of 40 us mean (env LATENCY_US), no body or
# background but uniform noise events. Env FREQS=f0,f1,... sets the frequencies; LAYOUT=square
# four coplanar LEDs 20 cm apart (with FREQS). The body circles 1.2 m in front of a pinhole camera, tilting up to 20 deg.
# PROFILE=gauss makes each LED a Gaussian spot of sigma DISC_RADIUS_PX / 2 instead: a pixel of
# relative intensity I >= 0.05 fires 1 + int(4 I) events an edge, 20 us apart, after a latency
# whose mean grows towards the spot's rim (LATENCY_US times 1.5 - I), as a dim pixel is slower.
# BODIES=N flies N such bodies side by side (quad0, quad1, ...; their own gt_<name>.tum), each on
# its own phase of the motion; their LEDs blink at 700 Hz and up in steps of 100 Hz unless FREQS
# gives one frequency per LED of every body.
# HOT=N adds N hot pixels, each firing at random (Poisson, 200-5000 Hz, either polarity).
# CAMERA=fy_ratio,cx_offset_px,cy_offset_px,k2,p1,p2,k3 sets the rest of the plumb_bob model
# (fy = FOCAL_PX * fy_ratio, the principal point off the centre, the other distortion terms).
# Writes OUTDIR/events.txt (t_us x y p), camera.yaml, markers.yaml, gt.tum (camera_from_body,
# 1 kHz) and leds.csv (each LED's pixel, 1 kHz). Standard library only; 1.5 s of events.
# Usage: disc_led_stream.py OUTDIR WIDTH HEIGHT FOCAL_PX DISC_RADIUS_PX NOISE_HZ_PER_PIXEL SEED
#        [DUTY_CYCLE (0.5)] [K1 (radial distortion, 0)]
# Then: evmocap track OUTDIR/events.txt --camera OUTDIR/camera.yaml --markers OUTDIR/markers.yaml
#       --out T; evmocap eval --est T/quad.tum --ref OUTDIR/gt.tum --align none --out E
import math, random, sys, os
out, W, H, F, R, noise_hz, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5]), float(sys.argv[6]), int(sys.argv[7])
duty = float(sys.argv[8]) if len(sys.argv) > 8 else 0.5
k1 = float(sys.argv[9]) if len(sys.argv) > 9 else 0.0
latency_us = float(os.environ.get('LATENCY_US', '40'))  # mean of the exponential latency
gauss = os.environ.get('PROFILE') == 'gauss'
reach_px = 2.45 * R / 2 if gauss else R  # intensity 0.05 at 2.45 sigma
random.seed(seed)
os.makedirs(out, exist_ok=True)
cx, cy = (W - 1) / 2, (H - 1) / 2
fy_ratio, k2, p1, p2, k3 = 1.0, 0.0, 0.0, 0.0, 0.0
if os.environ.get('CAMERA'):
    fy_ratio, cx_off, cy_off, k2, p1, p2, k3 = (float(v) for v in os.environ['CAMERA'].split(','))
    cx, cy = cx + cx_off, cy + cy_off
dur = 1.5
leds = [(0, 1150, (0.12, 0.0, 0.0)), (1, 1475, (0.0, 0.12, 0.0)), (2, 1890, (-0.12, 0.0, 0.01)),
        (3, 2330, (0.0, -0.12, 0.0)), (4, 2820, (0.05, 0.04, -0.06))]
if os.environ.get('LAYOUT') == 'square':  # four coplanar LEDs, 20 cm apart
    leds = [(0, 0, (0.1, 0.1, 0.0)), (1, 0, (-0.1, 0.1, 0.0)), (2, 0, (-0.1, -0.1, 0.0)),
            (3, 0, (0.1, -0.1, 0.0))]
body_count = int(os.environ.get('BODIES', '1'))
freqs = os.environ.get('FREQS')  # comma-separated, one per LED
if freqs:
    freqs = [float(f) for f in freqs.split(',')]
elif body_count > 1:
    freqs = [700.0 + 100.0 * k for k in range(body_count * len(leds))]
if freqs and len(freqs) < body_count * len(leds):
    sys.exit('FREQS needs one frequency per LED of every body')
# Per body: its name, LEDs, and its offset from the single body's path (metres) and in time (s).
bodies = []
for b in range(body_count):
    body_leds = [(m, freqs[b * len(leds) + m] if freqs else f, pb) for m, f, pb in leds]
    offset = ((b - (body_count - 1) / 2) * 0.35, 0.12 * (b % 2) - 0.06 if body_count > 1 else 0.0)
    bodies.append(('quad' if body_count == 1 else 'quad%d' % b, body_leds, offset, 0.37 * b))
if any(f <= 0 for _, body_leds, _, _ in bodies for _, f, _ in body_leds):
    sys.exit('LAYOUT=square needs FREQS')
def rot(rx, ry, rz):
    cx_, sx = math.cos(rx), math.sin(rx); cy_, sy = math.cos(ry), math.sin(ry); cz, sz = math.cos(rz), math.sin(rz)
    Rx = [[1,0,0],[0,cx_,-sx],[0,sx,cx_]]; Ry = [[cy_,0,sy],[0,1,0],[-sy,0,cy_]]; Rz = [[cz,-sz,0],[sz,cz,0],[0,0,1]]
    mul = lambda A,B: [[sum(A[i][k]*B[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
    return mul(Rz, mul(Ry, Rx))
def pose(t, offset=(0.0, 0.0), delay=0.0):
    # camera_from_body: body 1.2 m in front, circling, tilting up to 25 degrees
    t += delay
    p = (offset[0] + 0.15*math.sin(2*math.pi*0.5*t), offset[1] + 0.1*math.sin(2*math.pi*0.8*t), 1.2 + 0.15*math.sin(2*math.pi*0.3*t))
    Rm = rot(math.pi + 0.35*math.sin(2*math.pi*0.6*t), 0.3*math.sin(2*math.pi*0.4*t+1), 0.5*t)
    return p, Rm
def project(P):
    x, y = P[0]/P[2], P[1]/P[2]
    r2 = x*x + y*y; d = 1 + k1*r2 + k2*r2*r2 + k3*r2*r2*r2
    xd = x*d + 2*p1*x*y + p2*(r2 + 2*x*x)
    yd = y*d + p1*(r2 + 2*y*y) + 2*p2*x*y
    return F*xd + cx, F*fy_ratio*yd + cy
def quat(Rm):
    tr = Rm[0][0]+Rm[1][1]+Rm[2][2]
    if tr > 0:
        s = math.sqrt(tr+1)*2; return ((Rm[2][1]-Rm[1][2])/s, (Rm[0][2]-Rm[2][0])/s, (Rm[1][0]-Rm[0][1])/s, s/4)
    i = max(range(3), key=lambda k: Rm[k][k]); j, k = (i+1)%3, (i+2)%3
    s = math.sqrt(1 + Rm[i][i] - Rm[j][j] - Rm[k][k])*2
    q = [0,0,0,0]; q[i] = s/4; q[j] = (Rm[j][i]+Rm[i][j])/s; q[k] = (Rm[k][i]+Rm[i][k])/s; q[3] = (Rm[k][j]-Rm[j][k])/s
    return tuple(q)
events = []
for mid, f, pb, offset, delay in ((m, f, pb, o, d) for _, body_leds, o, d in bodies for m, f, pb in body_leds):
    period = 1e6 / f; phase = random.uniform(0, period)
    n = 0
    while True:
        for edge, pol in ((0.0, 1), (duty*period, 0)):
            t = phase + n*period + edge
            if t >= dur*1e6: break
            p, Rm = pose(t*1e-6, offset, delay)
            P = [sum(Rm[i][k]*pb[k] for k in range(3)) + p[i] for i in range(3)]
            u, v = project(P)
            for yy in range(int(v-reach_px)-1, int(v+reach_px)+2):
                for xx in range(int(u-reach_px)-1, int(u+reach_px)+2):
                    d2 = (xx-u)**2 + (yy-v)**2
                    if not (0 <= xx < W and 0 <= yy < H and d2 <= reach_px*reach_px): continue
                    if random.random() >= 0.97: continue
                    if not gauss:
                        events.append((int(t + random.expovariate(1 / latency_us)), xx, yy, pol))
                        continue
                    I = math.exp(-d2 / (2 * (R / 2) ** 2))
                    t0 = t + random.expovariate(1 / (latency_us * (1.5 - I)))
                    for k in range(1 + int(4 * I)):
                        events.append((int(t0 + 20.0 * k + random.uniform(0, 3)), xx, yy, pol))
        else:
            n += 1; continue
        break
nn = int(noise_hz * W * H * dur)
for _ in range(nn):
    events.append((random.randrange(int(dur*1e6)), random.randrange(W), random.randrange(H), random.randrange(2)))
for _ in range(int(os.environ.get('HOT', '0'))):
    hx, hy, rate_hz, t = random.randrange(W), random.randrange(H), random.uniform(200, 5000), 0.0
    while True:
        t += random.expovariate(rate_hz / 1e6)
        if t >= dur*1e6: break
        events.append((int(t), hx, hy, random.randrange(2)))
events.sort()
with open(out + '/events.txt', 'w') as fo:
    for e in events: fo.write('%d %d %d %d\n' % e)
for name, _, offset, delay in bodies:
    with open(out + ('/gt.tum' if body_count == 1 else '/gt_%s.tum' % name), 'w') as fo:
        for i in range(int(dur*1000)):
            t = i*1e-3; p, Rm = pose(t, offset, delay); q = quat(Rm)
            fo.write('%.6f %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n' % (t, p[0], p[1], p[2], q[0], q[1], q[2], q[3]))
with open(out + '/leds.csv', 'w') as fo:
    fo.write('t_s,body,marker,u_px,v_px,visible\n')
    for i in range(int(dur*1000)):
        t = i*1e-3
        for name, body_leds, offset, delay in bodies:
            p, Rm = pose(t, offset, delay)
            for mid, f, pb in body_leds:
                P = [sum(Rm[a][k]*pb[k] for k in range(3)) + p[a] for a in range(3)]
                u, v = project(P); fo.write('%.6f,%s,%d,%.4f,%.4f,1\n' % (t, name, mid, u, v))
with open(out + '/markers.yaml', 'w') as fo:
    fo.write('bodies:\n')
    for name, body_leds, _, _ in bodies:
        fo.write('  - name: %s\n    markers:\n' % name)
        for mid, f, pb in body_leds: fo.write('      - {id: %d, frequency_hz: %g, position_m: [%g, %g, %g]}\n' % (mid, f, *pb))
with open(out + '/camera.yaml', 'w') as fo:
    fo.write('image_width: %d\nimage_height: %d\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [%g, 0, %g, 0, %g, %g, 0, 0, 1]\n'
             'distortion_model: plumb_bob\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [%g, %g, %g, %g, %g]\n'
             % (W, H, F, cx, F * fy_ratio, cy, k1, k2, p1, p2, k3))
print(len(events), 'events')

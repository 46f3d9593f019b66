"""Robots driven by their real firmware (venus_host, venus_simavr) through real ptys, the side
channel turning wheels and feeding encoders and the light sensor; bad boards never stop the sim."""
from __future__ import annotations

import math
import os
import signal
import sys
import time

import pytest
import serial

from services.sim.boards import Board, BoardSpec, Boards, parse_line
from services.sim.engine import ROBOT_IDS, SimConfig, Simulation
from services.sim.motors import COUNTS_PER_M, spec_powers
from services.sim.runner import Runner

HOST = BoardSpec(kind="host")
SIMAVR = BoardSpec(kind="simavr")


def line(cmd: str, seq: int, *params: int) -> bytes:
    """A state-changing protocol line: CMD seq checksum params..., checksum = sum of |params|."""
    return f"{cmd} {seq} {sum(abs(p) for p in params)} {' '.join(str(p) for p in params)}\r".encode()


def pairs(powers) -> list[int]:
    out = []
    for m, p in enumerate(powers):
        out += [m, p]
    return out


def ask(port: serial.Serial, data: bytes, timeout_s: float = 1.0) -> bytes:
    port.reset_input_buffer()
    port.write(data)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        got = port.read(1)
        if got:
            time.sleep(0.02)
            return got + port.read(port.in_waiting)
    return b""


@pytest.fixture
def one_robot_sim():
    sim = Simulation(SimConfig(seed=1))
    for rid in ROBOT_IDS[1:]:
        sim.lift(rid)
    sim.place_ball(1.2, 0.9)
    sim.place_robot(ROBOT_IDS[0], -0.6, -0.3, 0.4)
    return sim


def run_with(boards: Boards, sim: Simulation, port: serial.Serial, wall_s: float) -> Runner:
    runner = Runner(sim, boards)
    runner.run_for(wall_s)
    return runner


def open_port(board: Board, link: str) -> serial.Serial:
    assert board.wait_ready(10.0) and os.path.islink(link) and os.path.realpath(link) == board.pty
    port = serial.Serial(link, 115200, timeout=0.05)
    deadline = time.monotonic() + 5.0
    while not board.client_open and time.monotonic() < deadline:
        time.sleep(0.01)
    time.sleep(0.3)  # the board boots after the reset the open caused
    return port


def drive_and_check(spec: BoardSpec, sim: Simulation, tmp_path) -> None:
    rid = ROBOT_IDS[0]
    boards = Boards(sim, spec, link_dir=str(tmp_path))
    boards.boards = {rid: boards.boards[rid]}  # one board is enough here
    boards.start()
    try:
        board = boards.boards[rid]
        port = open_port(board, str(tmp_path / rid))
        runner = Runner(sim, boards)
        runner.run_for(0.2)
        assert ask(port, b"H\r").startswith(b"D")
        r = sim.robot(rid)
        x0, y0, h0 = r.x, r.y, r.heading
        direction = math.radians(90)  # to the robot's left, anticlockwise from its front
        assert ask(port, line("V", 1, *pairs(spec_powers(direction)))).startswith(b"D")
        runner.run_for(0.35)  # well inside the firmware's move-forever watchdog
        moved = math.atan2(r.y - y0, r.x - x0)
        assert math.hypot(r.x - x0, r.y - y0) > 0.1
        err = abs((moved - (h0 + direction) + math.pi) % (2 * math.pi) - math.pi)
        assert err < math.radians(6), math.degrees(err)
        # S stops every motor; the robot comes to rest
        assert ask(port, line("S", 2)).startswith(b"D")
        runner.run_for(0.3)
        assert math.hypot(r.vx, r.vy) < 0.01 and all(p == 0 for p in r.drive.power[:4])
        # R runs until the mean encoder count reaches the units: the encoder feed closes the loop
        x1, y1 = r.x, r.y
        units = 240
        assert ask(port, line("R", 3, units, *pairs(spec_powers(0.0, 60)))).startswith(b"D")
        runner.run_for(1.5)
        travelled = math.hypot(r.x - x1, r.y - y1)
        expected = units / (COUNTS_PER_M * math.cos(math.pi / 4))
        assert abs(travelled - expected) < 0.15 * expected, (travelled, expected)
        assert ask(port, b"I\r").startswith(b"D")  # every motor stopped
        # the light sensor: ball in the grabber's mouth or not
        sim.place_ball(*r.to_world(0.14, 0.0))
        runner.run_for(0.1)
        assert ask(port, b"A 120\r").startswith(b"D")
        sim.place_ball(1.2, 0.9)
        runner.run_for(0.1)
        assert ask(port, b"A 120\r").startswith(b"N")
        assert board.bad_lines == 0
        port.close()
    finally:
        boards.stop()


def test_host_firmware_through_its_pty_moves_the_robot_as_commanded(one_robot_sim, tmp_path):
    drive_and_check(HOST, one_robot_sim, tmp_path)


def test_avr_firmware_in_simavr_moves_the_robot_as_commanded(one_robot_sim, tmp_path):
    drive_and_check(SIMAVR, one_robot_sim, tmp_path)


def test_a_killed_board_is_restarted_behind_the_same_link(one_robot_sim, tmp_path):
    sim = one_robot_sim
    rid = ROBOT_IDS[0]
    boards = Boards(sim, HOST, link_dir=str(tmp_path))
    boards.boards = {rid: boards.boards[rid]}
    boards.start()
    try:
        board = boards.boards[rid]
        first_pid = board.pid
        os.kill(first_pid, signal.SIGKILL)
        runner = Runner(sim, boards)
        deadline = time.monotonic() + 5.0
        while (board.pid in (0, first_pid) or not board.pty) and time.monotonic() < deadline:
            runner.run_for(0.05)
        assert board.alive and board.pid != first_pid and board.deaths == 1 and board.restarts == 1
        port = open_port(board, str(tmp_path / rid))
        assert ask(port, b"H\r").startswith(b"D")
        port.close()
    finally:
        boards.stop()
    assert not board.alive


def test_malformed_lines_and_a_dying_board_never_stop_the_sim(one_robot_sim, tmp_path):
    """A real process that speaks garbage and exits: counted, logged, restarted; the sim goes on."""
    script = ("import sys,time\n"
              "print('0 ready pty=/dev/null', flush=True)\n"
              "for l in ['garbage', '12 motor 9 50', '13 motor 0 500', 'x motor 0 5', '', '14 warp 1',\n"
              "          '15 motor 0 40']: print(l, flush=True)\n"
              "time.sleep(0.2)\n"
              "sys.exit(3)\n")
    spec = BoardSpec(command=(sys.executable, "-c", script))
    sim = one_robot_sim
    rid = ROBOT_IDS[0]
    boards = Boards(sim, spec)
    boards.boards = {rid: boards.boards[rid]}
    boards.start()
    try:
        runner = Runner(sim, boards)
        runner.run_for(1.5)
        board = boards.boards[rid]
        assert board.bad_lines >= 5
        assert board.deaths >= 1 and board.restarts >= 1
        assert runner.steps > 200  # the sim kept stepping
    finally:
        boards.stop()


def test_parse_line():
    ev = parse_line("123 motor 2 -45\n")
    assert (ev.us, ev.word, ev.args) == (123, "motor", ["2", "-45"])
    assert parse_line("0 ready pty=/dev/pts/3").args == ["pty=/dev/pts/3"]
    for bad in ("", "motor 1 2", "5 motor 1", "5 motor 6 10", "5 float x", "5 unknown", "-1 reset"):
        with pytest.raises(ValueError):
            parse_line(bad)


def test_fast_host_firmware_and_the_sim_share_one_clock(one_robot_sim, tmp_path):
    """--speed 4: the host board's millis() and the physics both run four times faster, so a
    timed M move of 600 board-ms drives for 600 simulated ms (150 ms of wall time)."""
    sim = one_robot_sim
    rid = ROBOT_IDS[0]
    speed = 4.0
    boards = Boards(sim, BoardSpec(kind="host", speed=speed), link_dir=str(tmp_path))
    boards.boards = {rid: boards.boards[rid]}
    boards.start()
    try:
        board = boards.boards[rid]
        port = open_port(board, str(tmp_path / rid))
        runner = Runner(sim, boards, speed=speed)
        runner.run_for(0.05)
        assert ask(port, b"H\r").startswith(b"D")
        r = sim.robot(rid)
        x0, y0 = r.x, r.y
        t0 = sim.time_s
        assert ask(port, line("M", 1, 600, *pairs(spec_powers(0.0, 60)))).startswith(b"D")
        started = None
        stopped = None
        wall0 = time.monotonic()
        step = 0.0  # the sim time between two looks at the motors: what a start or stop may be seen late by
        while time.monotonic() - wall0 < 1.0:
            before = sim.time_s
            runner.tick()
            step = max(step, sim.time_s - before)
            running = any(p != 0 for p in r.drive.power[:4])
            if running and started is None:
                started = sim.time_s
            if started is not None and not running and stopped is None:
                stopped = sim.time_s
        assert sim.time_s - t0 > 0.8 * speed * 1.0  # the physics kept up with 4x
        assert started is not None and stopped is not None
        # both clocks run at 4x wall time; a look delayed by a loaded machine shows the start or the
        # stop up to one step late (CI's quiet machine: steps of a few ms; at load 15: 0.49 s seen)
        assert abs((stopped - started) - 0.6) < 0.1 + step, (stopped - started, step)
        assert math.hypot(r.x - x0, r.y - y0) > 0.1
        port.close()
    finally:
        boards.stop()

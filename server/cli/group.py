"""``motiontune group list|show|create|delete``: a store's trajectory groups, without a server."""

from __future__ import annotations

import argparse
import os
from typing import Any

from ._common import (
    Parser,
    UsageError,
    add_bound_options,
    json_line,
    open_store,
    store_errors,
    trajectory_bounds,
)


def register(sub: Any) -> None:
    g = sub.add_parser("group", help="trajectory groups in a store: list, show, create, delete (no server needed)")
    gs = g.add_subparsers(dest="group_cmd", required=True, parser_class=Parser)
    gl = gs.add_parser("list", help="one JSON line per group")
    gsh = gs.add_parser("show", help="a group and its members as JSON")
    gsh.add_argument("name", help="group name (or id)")
    gc = gs.add_parser("create", help="upload the CSVs as trajectories and make them a group")
    gc.add_argument("name", help="group name (unique in the store)")
    gc.add_argument("trajectories", nargs="*", metavar="CSV", help="the tuning members")
    gc.add_argument("--held-out", nargs="+", action="extend", default=None, metavar="CSV",
                    help="members reported after tuning, never tuned on")
    gc.add_argument("--description", default="", help="free text (default empty)")
    gc.add_argument("--mapping", default=None, help="column mapping of foreign logs: jsbsim | flightgear | MAP.json")
    add_bound_options(gc, "a member")
    gd = gs.add_parser("delete", help="delete a group (its trajectories stay unless --with-trajectories)")
    gd.add_argument("name", help="group name (or id)")
    gd.add_argument("--with-trajectories", action="store_true",
                    help="also delete the members that are in no other group")
    for sp in (gl, gsh, gc, gd):
        sp.add_argument("--data-dir", default="data", help="directory of the SQLite store (default ./data)")
    g.set_defaults(func=cmd_group)


def cmd_group(args: argparse.Namespace) -> int:
    """``motiontune group list|show|create|delete``: the store's trajectory groups, without a server."""
    import motioncore as mc

    from ..groups import add_group

    if args.group_cmd == "create":
        held = list(args.held_out or [])
        if not args.trajectories and not held:
            raise UsageError("group create: give the member CSVs")
        if not args.trajectories:
            raise UsageError("group create: at least one member must not be held out (the tuning members)")
        new = []
        for path, is_held in [(p, False) for p in args.trajectories] + [(p, True) for p in held]:
            try:
                traj = mc.read_trajectory(path, mapping=args.mapping, **trajectory_bounds(args))
            except (ValueError, OSError) as e:
                raise UsageError(f"trajectory {path}: {e}") from None
            new.append((traj, os.path.basename(path), is_held))
        store = open_store(args.data_dir, must_exist=False)
        try:
            gid = store_errors(add_group, store, args.name, args.description, [], "user", new)
            print(json_line(store.get_group(gid)))
        finally:
            store.close()
        return 0
    store = open_store(args.data_dir)
    try:
        if args.group_cmd == "list":
            for g in store.list_groups():
                print(json_line({k: g[k] for k in ("id", "name", "description", "origin", "n_tuning", "n_held_out")}))
        elif args.group_cmd == "show":
            print(json_line(store_errors(store.find_group, args.name)))
        else:  # delete
            g = store_errors(store.find_group, args.name)
            gone = store_errors(store.delete_group, g["id"], args.with_trajectories)
            print(json_line({"deleted": g["id"], "name": g["name"], "trajectories_deleted": gone}))
    finally:
        store.close()
    return 0
